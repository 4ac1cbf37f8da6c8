//! One calibration experiment: the whole chain of fig. 1 for one noise level and one seed (a
//! *unit*), pass by pass.
//!
//! A pass runs every orientation ([`Experiment::run_orientation`], or several at once in vector
//! lanes with [`Experiment::run_orientations`], the unit of parallel work, with the same results)
//! with the current coefficient estimates fed back into the computer, then reduces the
//! orientations to new estimates ([`Experiment::reduce`]). Per orientation and pass:
//!
//! 1. the gyro record is regenerated from its key ([`crate::model::imu`], [`crate::model::streams`]): the same
//!    data in every pass;
//! 2. the computer navigates the autonomous interval on the compensated outputs
//!    ([`crate::model::navigator`]); the output errors `X(t)` ([`crate::model::output_errors`]) are accumulated
//!    into the least-squares means of the fitted polynomial and its derivative, and every 10th
//!    sample is kept for the fit-residual diagnostic (`experiment/batch.rs`: 1 to 16
//!    orientations at once, one per vector lane, with the bits of one at a time);
//! 3. `F = dX/dt - A X` is fitted ([`crate::model::identification`]); the residual drift in navigation
//!    axes is `(F_1, dw_up, F_3)` with `dw_up` from the gyros (reduced model) or `F_6` (full model);
//! 4. back in body axes, the total drift is rebuilt from the residual with the estimate in use,
//!    exactly: `d_omega = (I + N^) d_res + N^ omega_k + C^`;
//! 5. the traditional method, on the same record, takes the time-averaged compensated gyro output
//!    minus the known Earth rate over the same autonomous interval, rebuilt the same way.
//!
//! The reduction computes `S_d(k)` and every applicable solver for both methods
//! ([`crate::model::calibration`]) and picks the estimate fed back next: the vector estimate (default)
//! or the configured scalar solver's. Each method feeds back its own estimate. Pure numerics: no
//! files, threads or progress here.

mod batch;

use std::sync::Arc;

use nalgebra::{Matrix3, Matrix6, SMatrix, SVector, Vector3};

use crate::model::accelerometer::{
    self, AccelerometerErrors, AccelerometerRecord, AccelerometerTruth, Unidentifiable,
};
use crate::model::alignment::{self, Alignment};
use crate::model::calibration::{self, CalibrationError, Designs, Estimate, Solver};
use crate::model::coefficients::GyroErrors;
use crate::model::error_model;
use crate::model::identification;
use crate::model::imu::GyroRecord;
use crate::model::lanes::{self, Width};
use crate::model::navigator::{Compensation, NavParams, SingularCompensation};
use crate::model::noise::NoiseModel;
use crate::model::output_errors::{FULL, REDUCED};
use crate::model::polyfit::{ChebyshevFit, FitError, Fits};
use crate::model::site::{EAST, NORTH, Site, UP};
use crate::model::spec::{ExperimentSpec, Feedback, Method};
use crate::model::streams::{Phase, StreamKey};
use crate::model::turntable::Orientation;

/// Why a unit could not be computed.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum RunError {
    /// The navigation errors of an orientation run overflowed.
    #[error("orientation {orientation}, pass {pass}: the navigation errors became non-finite")]
    NonFinite {
        /// The orientation, 1-based.
        orientation: u32,
        /// The pass.
        pass: u32,
    },
    /// A method's estimate cannot be compensated (its error matrix is singular).
    #[error("orientation {orientation}, pass {pass}, method {method}: {source}")]
    Compensation {
        /// The orientation, 1-based.
        orientation: u32,
        /// The pass.
        pass: u32,
        /// The method.
        method: &'static str,
        /// Why.
        source: SingularCompensation,
    },
    /// A solver failed on a method's drifts.
    #[error("pass {pass}, method {method}: {source}")]
    Calibration {
        /// The pass.
        pass: u32,
        /// The method.
        method: &'static str,
        /// Why.
        source: CalibrationError,
    },
    /// The specification is of the other scheme (the static runs or a table sequence).
    #[error("{0}")]
    Scheme(&'static str),
    /// The polynomial fit of X(t) failed.
    #[error("polynomial fit: {0}")]
    Fit(#[from] FitError),
    /// The accelerometer errors cannot be identified from the orientation set.
    #[error("pass {pass}, method {method}: {source}")]
    AccelerometerCalibration {
        /// The pass.
        pass: u32,
        /// The method.
        method: &'static str,
        /// Which coefficients are not identifiable.
        source: Unidentifiable,
    },
    /// The table sequence cannot run.
    #[error(transparent)]
    Sequence(#[from] crate::model::table_sequence::SequenceError),
    /// A specification of a table sequence that cannot run, with the reason.
    #[error("{0}")]
    SequenceSpec(String),
    /// The Kalman filter refused a step.
    #[error("pass {pass}: {source}")]
    Filter {
        /// The pass.
        pass: u32,
        /// Why.
        source: crate::model::kalman::KalmanError,
    },
}

/// The coefficient estimates the computer uses in a pass, one per method.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Estimates {
    /// The paper's method's estimate.
    pub paper: GyroErrors,
    /// The traditional method's estimate.
    pub traditional: GyroErrors,
    /// The accelerometer coefficients the paper's computer uses (zero without
    /// accelerometer errors in the truth).
    pub paper_accelerometer: AccelerometerErrors,
    /// The traditional method's accelerometer estimate, compensating its averaged outputs.
    pub traditional_accelerometer: AccelerometerErrors,
}

impl Estimates {
    /// Before the first pass: no compensation.
    pub fn initial() -> Self {
        Self {
            paper: GyroErrors::zero(),
            traditional: GyroErrors::zero(),
            paper_accelerometer: AccelerometerErrors::zero(),
            traditional_accelerometer: AccelerometerErrors::zero(),
        }
    }

    /// A method's accelerometer estimate.
    ///
    /// # Panics
    /// For [`Method::Kalman`], which the static scheme does not run.
    pub fn accelerometer(&self, m: Method) -> &AccelerometerErrors {
        match m {
            Method::Paper => &self.paper_accelerometer,
            Method::Traditional => &self.traditional_accelerometer,
            Method::Kalman => unreachable!("{STATIC_ONLY}"),
        }
    }

    /// The estimate of method `m`.
    ///
    /// # Panics
    /// For [`Method::Kalman`], which the static scheme does not run.
    pub fn get(&self, m: Method) -> &GyroErrors {
        match m {
            Method::Paper => &self.paper,
            Method::Traditional => &self.traditional,
            Method::Kalman => unreachable!("{STATIC_ONLY}"),
        }
    }
}

/// The static chain runs [`Method::STATIC`] only ([`Experiment::new`] refuses other methods).
pub(crate) const STATIC_ONLY: &str =
    "the static scheme runs the paper's and the traditional method only";

/// Which record of the sweep a unit reads.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct UnitNoise {
    /// Index of the noise level in the grid.
    pub sigma_index: u32,
    /// Per-sample gyro noise, rad/s.
    pub sigma_rad_s: f64,
    /// Seed index.
    pub seed: u32,
}

/// A method's drift in one orientation.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MethodDrift {
    /// The identified residual drift (compensated output minus truth), navigation axes, rad/s.
    pub residual_nav: Vector3<f64>,
    /// The total gyro drift rebuilt with the estimate in use, body axes, rad/s.
    pub total_body: Vector3<f64>,
}

/// The result of one orientation run.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct OrientationOutcome {
    /// 1-based.
    pub orientation: u32,
    /// The paper's method's drift.
    pub paper: MethodDrift,
    /// The traditional method's drift.
    pub traditional: MethodDrift,
    /// Polynomial-fit residual RMS per state of `X` (the seventh is 0 under yaw reset).
    pub fit_residual_rms: [f64; FULL],
    /// `F` components that a consistent model gives as zero: rows dV_e, dV_n, dr_n, dr_e
    /// (with accelerometer errors, the velocity rows carry the accelerometer error instead).
    pub model_consistency: [f64; 4],
    /// The accelerometer errors of both methods (m/s^2), with accelerometer errors in the truth.
    pub accelerometer: Option<AccelerometerDrifts>,
}

/// Both methods' accelerometer errors in one orientation (issue 16), as [`MethodDrift`] for the
/// gyros, m/s^2: the paper's from the velocity rows of `F` (north `F_3`, east `F_1`) with the Up
/// component from the averaged accelerometer outputs, the traditional one from the averaged
/// outputs minus the known gravity projection.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AccelerometerDrifts {
    /// The paper's method's accelerometer drift.
    pub paper: MethodDrift,
    /// The traditional method's accelerometer drift.
    pub traditional: MethodDrift,
}

impl OrientationOutcome {
    /// The drift of method `m`.
    ///
    /// # Panics
    /// For [`Method::Kalman`], which the static scheme does not run.
    pub fn drift(&self, m: Method) -> &MethodDrift {
        match m {
            Method::Paper => &self.paper,
            Method::Traditional => &self.traditional,
            Method::Kalman => unreachable!("{STATIC_ONLY}"),
        }
    }
}

/// A method's calibration in one pass.
#[derive(Debug, Clone, PartialEq)]
pub struct MethodPass {
    /// The method.
    pub method: Method,
    /// `S_d(k)`, eq. (9), per orientation.
    pub s_d: Vec<f64>,
    /// One estimate per evaluated solver, in [`Experiment::solvers`] order.
    pub estimates: Vec<Estimate>,
}

impl MethodPass {
    /// The estimate of `solver`, if it was evaluated.
    pub fn estimate(&self, solver: Solver) -> Option<&Estimate> {
        self.estimates.iter().find(|e| e.solver == solver)
    }
}

/// One pass of a unit.
#[derive(Debug, Clone, PartialEq)]
pub struct PassOutcome {
    /// The pass, from 0.
    pub pass: u32,
    /// The estimates the computer used in this pass.
    pub used: Estimates,
    /// The orientation runs, in the set's order.
    pub orientations: Vec<OrientationOutcome>,
    /// Both methods, in [`Method::STATIC`] order.
    pub methods: Vec<MethodPass>,
    /// The estimates for the next pass.
    pub next: Estimates,
    /// The accelerometer coefficients estimated in this pass (paper, traditional), with
    /// accelerometer errors in the truth.
    pub accelerometer: Option<[AccelerometerErrors; 2]>,
}

impl PassOutcome {
    /// Method `m`'s accelerometer estimate of this pass, with accelerometer errors in the truth.
    pub fn accelerometer_estimate(&self, m: Method) -> Option<&AccelerometerErrors> {
        let i = Method::STATIC.iter().position(|&x| x == m)?;
        self.accelerometer.as_ref().map(|a| &a[i])
    }

    /// The calibration of method `m`.
    pub fn method(&self, m: Method) -> &MethodPass {
        self.methods
            .iter()
            .find(|p| p.method == m)
            .expect("both methods are computed")
    }
}

/// One orientation run to fly ([`Experiment::run_requests`]): orientation `k` (0-based) of the
/// unit `noise` in pass `pass`, with the estimates `used` of that pass.
#[derive(Debug, Clone, Copy)]
pub struct RunRequest<'a> {
    /// The orientation, 0-based.
    pub k: usize,
    /// The feedback pass, 0-based.
    pub pass: u32,
    /// The unit: its grid point, noise level and seed.
    pub noise: &'a UnitNoise,
    /// The estimates the pass compensates with.
    pub used: &'a Estimates,
}

/// Per-thread buffer of the kept samples of the output-error record, reused across batches.
#[derive(Debug, Default)]
pub struct Scratch {
    kept: Vec<f64>,
}

/// One orientation run in the making: everything it needs before navigating.
struct Prepared {
    setup: Setup,
    number: u32,
    paper_comp: Compensation,
    trad_comp: Compensation,
    c_t: Matrix3<f64>,
    eps0: Vector3<f64>,
    rec: GyroRecord,
    /// The accelerometers' part, with accelerometer errors in the truth.
    acc: Option<AccelerometerRun>,
}

/// An orientation run's accelerometers: their record and both methods' compensations.
struct AccelerometerRun {
    rec: AccelerometerRecord,
    /// The true specific force, body axes.
    f_k: Vector3<f64>,
    paper_comp: Compensation,
    trad_comp: Compensation,
}

#[derive(Debug, Clone, Copy)]
struct Setup {
    orientation: Orientation,
    omega_k: Vector3<f64>,
}

/// Everything fixed across the units of a sweep.
#[derive(Debug, Clone)]
pub struct Experiment {
    site: Site,
    truth: GyroErrors,
    accelerometer: Option<AccelerometerTruth>,
    setups: Vec<Setup>,
    orientations: Vec<Orientation>,
    /// The solvers' designs of the orientations, factorised once for every pass.
    designs: Designs,
    nav: NavParams,
    /// The fit over every sample: its mean-value and mean-derivative weights give `F`.
    fit: Arc<ChebyshevFit>,
    /// The same fit over every `stride`-th sample, for the residual diagnostic.
    diagnostic_fit: Arc<ChebyshevFit>,
    stride: usize,
    a_reduced: Matrix6<f64>,
    a_full: SMatrix<f64, 7, 7>,
    steps: usize,
    alignment: Alignment,
    alignment_steps: usize,
    master_seed: u64,
    common_random_numbers: bool,
    /// The noise besides white noise.
    noise_model: NoiseModel,
    dt: f64,
    solver: Solver,
    solvers: Vec<Solver>,
    feedback: Feedback,
    passes: u32,
}

impl Experiment {
    /// The chain of one experiment, from its specification.
    pub fn new(spec: &ExperimentSpec) -> Result<Self, RunError> {
        Self::with_fits(spec, &mut Fits::default())
    }

    /// [`Self::new`], its polynomial fits taken from `fits` (shared with the other experiments
    /// of the same timing that `fits` has seen).
    pub fn with_fits(spec: &ExperimentSpec, fits: &mut Fits) -> Result<Self, RunError> {
        if spec.sequence.is_some() {
            return Err(RunError::Scheme(
                "a table sequence runs in model::sequence_experiment, not in the static chain",
            ));
        }
        if spec.methods.iter().any(|m| !Method::STATIC.contains(m)) {
            return Err(RunError::Scheme(STATIC_ONLY));
        }
        let steps = spec.autonomous_samples;
        let degree = spec.polynomial_degree;
        let fit = fits.get(steps + 1, degree, spec.autonomous_s)?;
        let stride = diagnostic_stride(steps, degree);
        let diagnostic_fit = fits.get(
            steps / stride + 1,
            degree,
            (steps / stride * stride) as f64 * spec.dt(),
        )?;
        let setups = spec
            .orientations
            .iter()
            .map(|o| Setup {
                orientation: *o,
                omega_k: o.earth_rate_body(&spec.site),
            })
            .collect();
        if spec.accelerometer.is_some() {
            accelerometer::check_identifiable(&spec.orientations).map_err(|source| {
                RunError::AccelerometerCalibration {
                    pass: 0,
                    method: "paper",
                    source,
                }
            })?;
        }
        let designs = Designs::new(&spec.site, &spec.orientations);
        let solvers = Solver::FROM_DRIFTS
            .into_iter()
            .filter(|&s| designs.check(s).is_ok())
            .collect();
        Ok(Self {
            site: spec.site,
            truth: spec.truth,
            accelerometer: spec.accelerometer,
            setups,
            orientations: spec.orientations.clone(),
            designs,
            nav: NavParams::new(&spec.site, spec.dt(), spec.yaw_reset),
            fit,
            diagnostic_fit,
            stride,
            a_reduced: error_model::reduced(&spec.site),
            a_full: error_model::full(&spec.site),
            steps,
            alignment: spec.alignment,
            alignment_steps: spec.alignment_samples,
            master_seed: spec.master_seed,
            common_random_numbers: spec.common_random_numbers,
            noise_model: spec.noise_model,
            dt: spec.dt(),
            solver: spec.solver,
            solvers,
            feedback: spec.feedback,
            passes: spec.passes(),
        })
    }

    /// The solvers' designs of the orientations at the site (kept factorised).
    pub fn designs(&self) -> &Designs {
        &self.designs
    }

    /// The solvers evaluated in every pass: each of closed-form, least-squares and vector that
    /// the site and orientations allow (the configured one always is).
    pub fn solvers(&self) -> &[Solver] {
        &self.solvers
    }

    /// The table orientations, in order.
    pub fn orientations(&self) -> &[Orientation] {
        &self.orientations
    }

    /// The number of orientations.
    pub fn orientation_count(&self) -> usize {
        self.setups.len()
    }

    /// Passes per unit.
    pub fn passes(&self) -> u32 {
        self.passes
    }

    /// IMU steps simulated by one orientation run (alignment included when simulated).
    pub fn steps_per_run(&self) -> usize {
        self.steps
            + if self.alignment == Alignment::Sensors {
                self.alignment_steps
            } else {
                0
            }
    }

    /// The true coefficients.
    pub fn truth(&self) -> &GyroErrors {
        &self.truth
    }

    /// The true accelerometer errors, if the truth has any.
    pub fn accelerometer_truth(&self) -> Option<&AccelerometerTruth> {
        self.accelerometer.as_ref()
    }

    fn key(&self, noise: &UnitNoise, orientation: u32, phase: Phase) -> StreamKey {
        StreamKey {
            master_seed: self.master_seed,
            seed: noise.seed,
            orientation,
            phase,
            sigma_index: if self.common_random_numbers {
                None
            } else {
                Some(noise.sigma_index)
            },
        }
    }

    /// Run orientation `k` (0-based) of a pass with the estimates `used`.
    pub fn run_orientation(
        &self,
        k: usize,
        pass: u32,
        noise: &UnitNoise,
        used: &Estimates,
        scratch: &mut Scratch,
    ) -> Result<OrientationOutcome, RunError> {
        let run = RunRequest {
            k,
            pass,
            noise,
            used,
        };
        // One run takes one lane at any width.
        let mut out = self.run_requests(&[run], Width::Two, scratch);
        out.pop().expect("one run")
    }

    /// Run orientations `first..first + count` (0-based) of a pass with the estimates `used`,
    /// `width` of them at a time in vector lanes (what is left at the end, fewer: 4, 2 or 1 at a
    /// time). The same results, bit for bit, as [`Self::run_orientation`] on each, at every width;
    /// the first error in orientation order if any run fails.
    #[allow(clippy::too_many_arguments)] // the arguments of run_orientation, and two
    pub fn run_orientations(
        &self,
        first: usize,
        count: usize,
        width: Width,
        pass: u32,
        noise: &UnitNoise,
        used: &Estimates,
        scratch: &mut Scratch,
    ) -> Result<Vec<OrientationOutcome>, RunError> {
        let runs: Vec<RunRequest> = (first..first + count)
            .map(|k| RunRequest {
                k,
                pass,
                noise,
                used,
            })
            .collect();
        self.run_requests(&runs, width, scratch)
            .into_iter()
            .collect()
    }

    /// Run `runs`, which may belong to different units and passes of this experiment, `width`
    /// of them at a time in vector lanes (then 4, 2 or 1 for what is left): each run's outcome,
    /// in the order of `runs`, the same bits as [`Self::run_orientation`] on it alone. A run that
    /// cannot start (its compensation fails) or ends in non-finite numbers fails alone.
    pub fn run_requests(
        &self,
        runs: &[RunRequest<'_>],
        width: Width,
        scratch: &mut Scratch,
    ) -> Vec<Result<OrientationOutcome, RunError>> {
        let mut out: Vec<Option<Result<OrientationOutcome, RunError>>> =
            (0..runs.len()).map(|_| None).collect();
        let (mut ready, mut index) = (Vec::with_capacity(runs.len()), Vec::new());
        for (i, r) in runs.iter().enumerate() {
            match self.prepare(r.k, r.pass, r.noise, r.used) {
                Ok(p) => {
                    ready.push(p);
                    index.push(i);
                }
                Err(e) => out[i] = Some(Err(e)),
            }
        }
        let (mut rest, mut rest_index) = (&mut ready[..], &index[..]);
        while !rest.is_empty() {
            let lanes = width.batch(rest.len());
            let (batch, tail) = std::mem::take(&mut rest).split_at_mut(lanes);
            let (batch_index, tail_index) = rest_index.split_at(lanes);
            let batch_runs: Vec<&RunRequest> = batch_index.iter().map(|&i| &runs[i]).collect();
            let finished = if self.nav.yaw_reset {
                self.simulate_and_finish::<REDUCED>(batch, &batch_runs, &mut scratch.kept)
            } else {
                self.simulate_and_finish::<FULL>(batch, &batch_runs, &mut scratch.kept)
            };
            for (&i, result) in batch_index.iter().zip(finished) {
                out[i] = Some(result);
            }
            (rest, rest_index) = (tail, tail_index);
        }
        out.into_iter()
            .map(|o| o.expect("every run prepared or failed"))
            .collect()
    }

    /// Navigate `batch`, the prepared `runs`, one per lane, and finish each.
    fn simulate_and_finish<const C: usize>(
        &self,
        batch: &mut [Prepared],
        runs: &[&RunRequest<'_>],
        kept: &mut Vec<f64>,
    ) -> Vec<Result<OrientationOutcome, RunError>> {
        let sims = lanes::dispatch(
            batch.len(),
            batch::Batch::<C> {
                exp: self,
                runs: batch,
                kept,
            },
        );
        batch
            .iter()
            .zip(runs)
            .zip(&sims)
            .map(|((prepared, r), sim)| self.finish(prepared, r.pass, r.used, sim))
            .collect()
    }

    /// Everything an orientation run needs before navigating: compensations, alignment, record.
    fn prepare(
        &self,
        k: usize,
        pass: u32,
        noise: &UnitNoise,
        used: &Estimates,
    ) -> Result<Prepared, RunError> {
        let setup = self.setups[k];
        let number = k as u32 + 1;
        let comp_err = |method: Method| {
            move |source| RunError::Compensation {
                orientation: number,
                pass,
                method: method.name(),
                source,
            }
        };
        let paper_comp =
            Compensation::new(&used.paper, &setup.omega_k).map_err(comp_err(Method::Paper))?;
        let trad_comp = Compensation::new(&used.traditional, &setup.omega_k)
            .map_err(comp_err(Method::Traditional))?;
        let c_t = setup.orientation.c_b_n;
        let acc = self
            .accelerometer
            .as_ref()
            .map(|truth| self.prepare_accelerometers(truth, &setup, noise, number, pass, used))
            .transpose()?;
        let eps0 = match self.alignment {
            Alignment::Reference => Vector3::zeros(),
            Alignment::Sensors => {
                let mut rec = self.record(&setup, noise, number, Phase::Alignment);
                let mut sum = KahanSum3::default();
                for _ in 0..self.alignment_steps {
                    sum.add(&rec.next_error());
                }
                let mean = sum.value() / self.alignment_steps as f64;
                let drift = c_t * paper_comp.residual(&mean);
                match (&self.accelerometer, &acc) {
                    (Some(truth), Some(a)) => {
                        let force = c_t
                            * a.paper_comp.residual(
                                &self.alignment_force_error(truth, &setup, noise, number),
                            );
                        alignment::coarse_alignment_error_with_force(&self.site, &drift, &force)
                    }
                    _ => alignment::coarse_alignment_error(&self.site, &drift),
                }
            }
        };
        let rec = self.record(&setup, noise, number, Phase::Autonomous);
        Ok(Prepared {
            setup,
            number,
            paper_comp,
            trad_comp,
            c_t,
            eps0,
            rec,
            acc,
        })
    }

    /// The accelerometers of an orientation run: record and both methods' compensations.
    fn prepare_accelerometers(
        &self,
        truth: &AccelerometerTruth,
        setup: &Setup,
        noise: &UnitNoise,
        number: u32,
        pass: u32,
        used: &Estimates,
    ) -> Result<AccelerometerRun, RunError> {
        let f_k = accelerometer::specific_force_body(&setup.orientation, &self.site);
        let comp = |method: Method| {
            let e = used.accelerometer(method);
            Compensation::from_parts(&e.n_matrix(), &e.bias(), &f_k).map_err(|source| {
                RunError::Compensation {
                    orientation: number,
                    pass,
                    method: method.name(),
                    source,
                }
            })
        };
        Ok(AccelerometerRun {
            rec: AccelerometerRecord::new(
                truth,
                &setup.orientation,
                &self.site,
                self.dt,
                self.key(noise, number, Phase::AccelerometerAutonomous),
            ),
            f_k,
            paper_comp: comp(Method::Paper)?,
            trad_comp: comp(Method::Traditional)?,
        })
    }

    /// The mean raw accelerometer error over the alignment interval, body axes, m/s^2.
    fn alignment_force_error(
        &self,
        truth: &AccelerometerTruth,
        setup: &Setup,
        noise: &UnitNoise,
        number: u32,
    ) -> Vector3<f64> {
        let key = self.key(noise, number, Phase::AccelerometerAlignment);
        let mut rec = AccelerometerRecord::new(truth, &setup.orientation, &self.site, self.dt, key);
        let mut sum = KahanSum3::default();
        for _ in 0..self.alignment_steps {
            sum.add(&rec.next_error());
        }
        sum.value() / self.alignment_steps as f64
    }

    /// Identification (the fit diagnostic, `F`) and reconstruction of one simulated orientation.
    fn finish<const C: usize>(
        &self,
        lane: &Prepared,
        pass: u32,
        used: &Estimates,
        sim: &Simulated<C>,
    ) -> Result<OrientationOutcome, RunError> {
        let (setup, c_t, number) = (&lane.setup, &lane.c_t, lane.number);
        let rms = sim.fit_residual_rms;
        let a = SMatrix::<f64, C, C>::from_fn(|i, j| {
            if C == REDUCED {
                self.a_reduced[(i, j)]
            } else {
                self.a_full[(i, j)]
            }
        });
        let input = identification::model_input_from_means(&a, &sim.mean_x, &sim.mean_dx, rms);
        let mut fit_residual_rms = [0.0; FULL];
        fit_residual_rms[..C].copy_from_slice(&rms);
        let up = (c_t * lane.paper_comp.residual(&sim.mean_error))[UP];
        let paper_nav = input.drift_nav(up);
        let mean_error = sim.mean_error;
        if !(paper_nav.iter().chain(&mean_error).all(|x| x.is_finite())) {
            return Err(RunError::NonFinite {
                orientation: number,
                pass,
            });
        }
        let paper_body = c_t.transpose() * paper_nav;
        let trad_residual = lane.trad_comp.residual(&mean_error);
        let accelerometer = match (&lane.acc, &sim.mean_force_error) {
            (Some(acc), Some(mean)) => Some(accelerometer_drifts(
                acc,
                c_t,
                used,
                [input.f[2], input.f[0]],
                mean,
            )),
            _ => None,
        };
        if accelerometer.is_some_and(|a| !a.paper.total_body.iter().all(|x| x.is_finite())) {
            return Err(RunError::NonFinite {
                orientation: number,
                pass,
            });
        }
        Ok(OrientationOutcome {
            orientation: number,
            paper: MethodDrift {
                residual_nav: paper_nav,
                total_body: Compensation::reconstruct(&used.paper, &paper_body, &setup.omega_k),
            },
            traditional: MethodDrift {
                residual_nav: c_t * trad_residual,
                total_body: Compensation::reconstruct(
                    &used.traditional,
                    &trad_residual,
                    &setup.omega_k,
                ),
            },
            fit_residual_rms,
            model_consistency: consistency(&input.f),
            accelerometer,
        })
    }

    fn record(&self, setup: &Setup, noise: &UnitNoise, number: u32, phase: Phase) -> GyroRecord {
        GyroRecord::with_model(
            &self.truth,
            &setup.orientation,
            &self.site,
            noise.sigma_rad_s,
            &self.noise_model,
            self.dt,
            self.key(noise, number, phase),
        )
    }

    /// Reduce the orientations of a pass to estimates and the feedback for the next pass.
    pub fn reduce(
        &self,
        pass: u32,
        used: Estimates,
        orientations: Vec<OrientationOutcome>,
    ) -> Result<PassOutcome, RunError> {
        let n_d = self.designs.signals();
        let mut methods = Vec::with_capacity(2);
        let mut next = used;
        for method in Method::STATIC {
            let drifts: Vec<_> = orientations
                .iter()
                .map(|o| o.drift(method).total_body)
                .collect();
            let estimates = self
                .solvers
                .iter()
                .map(|&s| self.designs.estimate(s, &drifts))
                .collect::<Result<Vec<_>, _>>()
                .map_err(|source| RunError::Calibration {
                    pass,
                    method: method.name(),
                    source,
                })?;
            let pick = match self.feedback {
                Feedback::Vector => Solver::Vector,
                Feedback::Scalar => self.solver,
            };
            let fb = estimates
                .iter()
                .find(|e| e.solver == pick)
                .expect("feedback solver is evaluated")
                .feedback();
            match method {
                Method::Paper => next.paper = fb,
                Method::Traditional => next.traditional = fb,
                Method::Kalman => unreachable!("{STATIC_ONLY}"),
            }
            methods.push(MethodPass {
                method,
                s_d: calibration::scalar_products(&self.site, n_d, &drifts),
                estimates,
            });
        }
        let accelerometer = self.reduce_accelerometers(pass, &orientations, &mut next)?;
        Ok(PassOutcome {
            pass,
            used,
            orientations,
            methods,
            next,
            accelerometer,
        })
    }

    /// Both methods' accelerometer coefficients from the orientations' total accelerometer
    /// errors ([`accelerometer::calibrate`]), also set as the next pass's estimates in `next`.
    fn reduce_accelerometers(
        &self,
        pass: u32,
        orientations: &[OrientationOutcome],
        next: &mut Estimates,
    ) -> Result<Option<[AccelerometerErrors; 2]>, RunError> {
        if self.accelerometer.is_none() {
            return Ok(None);
        }
        let mut out = [AccelerometerErrors::zero(); 2];
        for (slot, method) in out.iter_mut().zip(Method::STATIC) {
            let errors: Vec<_> = orientations
                .iter()
                .map(|o| {
                    let a = o
                        .accelerometer
                        .as_ref()
                        .expect("every run has accelerometers");
                    match method {
                        Method::Paper => a.paper.total_body,
                        Method::Traditional => a.traditional.total_body,
                        Method::Kalman => unreachable!("{STATIC_ONLY}"),
                    }
                })
                .collect();
            *slot = accelerometer::calibrate(&self.site, &self.orientations, &errors).map_err(
                |source| RunError::AccelerometerCalibration {
                    pass,
                    method: method.name(),
                    source,
                },
            )?;
        }
        next.paper_accelerometer = out[0];
        next.traditional_accelerometer = out[1];
        Ok(Some(out))
    }

    /// Every pass of one unit, sequentially, at the widest width this CPU has (what `verify` and
    /// the tests use; the sweep engine schedules the same calls in parallel).
    pub fn run_unit(&self, noise: &UnitNoise) -> Result<Vec<PassOutcome>, RunError> {
        self.run_unit_at(noise, Width::detect())
    }

    /// [`Self::run_unit`] at `width` lanes: the same results at every width.
    pub fn run_unit_at(
        &self,
        noise: &UnitNoise,
        width: Width,
    ) -> Result<Vec<PassOutcome>, RunError> {
        let mut scratch = Scratch::default();
        let mut used = Estimates::initial();
        let mut passes = Vec::with_capacity(self.passes as usize);
        for pass in 0..self.passes {
            let outcomes = self.run_orientations(
                0,
                self.setups.len(),
                width,
                pass,
                noise,
                &used,
                &mut scratch,
            )?;
            let outcome = self.reduce(pass, used, outcomes)?;
            used = outcome.next;
            passes.push(outcome);
        }
        Ok(passes)
    }
}

/// The fit-residual diagnostic (`fit_rms_*` in the runs table) is the RMS residual of the same
/// degree-p fit over every `DIAGNOSTIC_STRIDE`-th sample (every sample when the interval is too
/// short for that): a full second pass over 60 000 samples would double the cost of a run for a
/// diagnostic, while `F` itself always uses every sample.
pub const DIAGNOSTIC_STRIDE: usize = 10;

fn diagnostic_stride(steps: usize, degree: usize) -> usize {
    if steps / DIAGNOSTIC_STRIDE + 1 >= 4 * (degree + 1) {
        DIAGNOSTIC_STRIDE
    } else {
        1
    }
}

/// What a simulated autonomous interval leaves besides its record.
struct Simulated<const C: usize> {
    /// Mean raw gyro error over the interval, body axes, rad/s.
    mean_error: Vector3<f64>,
    /// Mean raw accelerometer error over the interval, body axes, m/s^2 (with accelerometer
    /// errors in the truth).
    mean_force_error: Option<Vector3<f64>>,
    /// Means over the samples of the fitted polynomials and of their derivatives.
    mean_x: SVector<f64, C>,
    mean_dx: SVector<f64, C>,
    /// The diagnostic fit's residual RMS per state.
    fit_residual_rms: [f64; C],
}

/// Both methods' accelerometer errors of one orientation: the paper's residual in navigation
/// axes from the velocity rows of `F` (`f_v = [north, east]`) and the Up component of the
/// averaged compensated outputs, the traditional one from the averaged compensated outputs;
/// each rebuilt into the total error with the estimate in use, exactly as for the gyros.
fn accelerometer_drifts(
    acc: &AccelerometerRun,
    c_t: &Matrix3<f64>,
    used: &Estimates,
    f_v: [f64; 2],
    mean: &Vector3<f64>,
) -> AccelerometerDrifts {
    let rebuild = |e: &AccelerometerErrors, residual: &Vector3<f64>| {
        Compensation::reconstruct_parts(&e.n_matrix(), &e.bias(), residual, &acc.f_k)
    };
    let mut paper_nav = c_t * acc.paper_comp.residual(mean);
    paper_nav[NORTH] = f_v[0];
    paper_nav[EAST] = f_v[1];
    let trad_residual = acc.trad_comp.residual(mean);
    AccelerometerDrifts {
        paper: MethodDrift {
            residual_nav: paper_nav,
            total_body: rebuild(&used.paper_accelerometer, &(c_t.transpose() * paper_nav)),
        },
        traditional: MethodDrift {
            residual_nav: c_t * trad_residual,
            total_body: rebuild(&used.traditional_accelerometer, &trad_residual),
        },
    }
}

/// The components of `F` that a consistent model gives as zero: rows dV_e, dV_n, dr_n, dr_e.
fn consistency<const C: usize>(f: &SVector<f64, C>) -> [f64; 4] {
    [f[0], f[2], f[4], f[5]]
}

/// Kahan-Babuska-Neumaier summation of 3-vectors: the mean of 60 000 equal samples stays exact
/// to round-off instead of drifting by N * eps.
#[derive(Debug, Default, Clone, Copy)]
pub(crate) struct KahanSum3 {
    sum: [f64; 3],
    comp: [f64; 3],
}

impl KahanSum3 {
    #[inline(always)]
    pub(crate) fn add(&mut self, v: &Vector3<f64>) {
        for i in 0..3 {
            let (s, x) = (self.sum[i], v[i]);
            let t = s + x;
            self.comp[i] += if s.abs() >= x.abs() {
                (s - t) + x
            } else {
                (x - t) + s
            };
            self.sum[i] = t;
        }
    }

    pub(crate) fn value(&self) -> Vector3<f64> {
        Vector3::new(
            self.sum[0] + self.comp[0],
            self.sum[1] + self.comp[1],
            self.sum[2] + self.comp[2],
        )
    }
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;
    use crate::model::noise::{GaussMarkov, correlation_cholesky};
    use crate::model::spec::test_spec;
    use crate::model::units::{arcsec_to_rad, deg_per_h_to_rad_per_s, rrw_deg_per_h_sqrt_h_to_si};

    /// Every noise model of [`crate::model::noise`] at once.
    pub(crate) fn colored() -> NoiseModel {
        let l = correlation_cholesky(&[[1.0, 0.5, 0.0], [0.5, 1.0, 0.0], [0.0, 0.0, 1.0]]).unwrap();
        NoiseModel {
            white_cholesky: Some(l),
            bias_instability: Some(GaussMarkov {
                sigma_rad_s: [deg_per_h_to_rad_per_s(0.01); 3],
                tau_s: [30.0; 3],
            }),
            rate_random_walk: Some([rrw_deg_per_h_sqrt_h_to_si(0.01); 3]),
            quantization_rad: Some([arcsec_to_rad(0.002); 3]),
        }
    }

    #[test]
    fn every_width_gives_the_outcomes_of_single_runs() {
        for (yaw_reset, with_colored) in [(true, false), (false, false), (true, true)] {
            let mut spec = test_spec(60.0);
            spec.yaw_reset = yaw_reset;
            if with_colored {
                spec.noise_model = colored();
                spec.master_seed = 4;
            }
            let exp = Experiment::new(&spec).unwrap();
            let noise = UnitNoise {
                sigma_index: 0,
                sigma_rad_s: 1e-7,
                seed: 3,
            };
            let used = Estimates::initial();
            let mut scratch = Scratch::default();
            let single: Vec<_> = (0..exp.orientation_count())
                .map(|k| {
                    exp.run_orientation(k, 0, &noise, &used, &mut scratch)
                        .unwrap()
                })
                .collect();
            // From orientation 1 on, 11 runs: at 8 lanes (and 16) a batch of 8 and the rest in
            // 2 + 1; at 4, two of 4 and 2 + 1. Sixteen lanes in one batch: the next test.
            for width in Width::ALL {
                let batched = exp
                    .run_orientations(1, 11, width, 0, &noise, &used, &mut scratch)
                    .unwrap();
                assert_eq!(batched, single[1..], "{width:?}, yaw_reset {yaw_reset}");
            }
        }
    }

    /// Issue 18: the runs of a batch may come from several units and passes (the scheduler's
    /// groups); each run gets the bits it gets alone, and a run that cannot start fails alone.
    #[test]
    fn runs_of_several_units_in_one_batch_keep_their_own_bits_and_fail_alone() {
        let exp = Experiment::new(&test_spec(60.0)).unwrap();
        let unit = |seed| UnitNoise {
            sigma_index: 0,
            sigma_rad_s: 1e-7,
            seed,
        };
        let (a, b) = (unit(1), unit(2));
        let first = Estimates::initial();
        let mut second = Estimates::initial();
        second.paper.scale_factor = [2e-4, -1e-4, 5e-5];
        second.traditional.bias_rad_s = [1e-7, 0.0, -2e-7];
        let mut singular = Estimates::initial();
        singular.paper.scale_factor = [-1.0; 3];
        let mut runs: Vec<RunRequest> = (0..5)
            .map(|k| RunRequest {
                k,
                pass: 0,
                noise: &a,
                used: &first,
            })
            .collect();
        runs.push(RunRequest {
            k: 2,
            pass: 1,
            noise: &b,
            used: &singular,
        });
        runs.extend((3..12).map(|k| RunRequest {
            k,
            pass: 1,
            noise: &b,
            used: &second,
        }));
        // 22 runs, 21 of which start: 16 lanes take a batch of 16 (both units, both passes),
        // then 4 and 1.
        runs.extend((5..12).map(|k| RunRequest {
            k,
            pass: 0,
            noise: &a,
            used: &first,
        }));
        let mut scratch = Scratch::default();
        for width in Width::ALL {
            let out = exp.run_requests(&runs, width, &mut scratch);
            assert_eq!(out.len(), runs.len());
            for (r, o) in runs.iter().zip(&out) {
                let alone = exp.run_orientation(r.k, r.pass, r.noise, r.used, &mut scratch);
                assert_eq!(o, &alone, "{width:?}, run {r:?}");
            }
            assert!(
                matches!(
                    out[5],
                    Err(RunError::Compensation {
                        orientation: 3,
                        pass: 1,
                        ..
                    })
                ),
                "{:?}",
                out[5]
            );
            assert_eq!(out.iter().filter(|o| o.is_err()).count(), 1);
        }
    }

    #[test]
    fn colored_noise_reaches_both_methods_as_the_record_says() {
        // Independent check of the folded hot path: the traditional drift of pass 0 (no
        // compensation) is the mean of the record regenerated sample by sample, and the paper's
        // drift differs from the white-only run by about the same amount.
        let mut spec = test_spec(60.0);
        spec.noise_model = colored();
        spec.master_seed = 4;
        let exp = Experiment::new(&spec).unwrap();
        let noise = UnitNoise {
            sigma_index: 0,
            sigma_rad_s: 1e-6,
            seed: 0,
        };
        let used = Estimates::initial();
        let mut scratch = Scratch::default();
        let k = 2;
        let out = exp
            .run_orientation(k, 0, &noise, &used, &mut scratch)
            .unwrap();
        let mut rec = exp.record(&exp.setups[k], &noise, k as u32 + 1, Phase::Autonomous);
        assert!(!rec.is_white());
        let mut sum = Vector3::zeros();
        for _ in 0..exp.steps {
            sum += rec.next_error();
        }
        let mean = sum / exp.steps as f64;
        let d = out.traditional.total_body - mean;
        assert!(d.norm() < 1e-12 * mean.norm(), "{d} vs {mean}");
        // Without the colored processes (same white draws) both methods move together.
        spec.noise_model = NoiseModel::white();
        let white = Experiment::new(&spec).unwrap();
        let w = white
            .run_orientation(k, 0, &noise, &used, &mut scratch)
            .unwrap();
        let shift_trad = out.traditional.total_body - w.traditional.total_body;
        let shift_paper = out.paper.total_body - w.paper.total_body;
        assert!(shift_trad.norm() > 1e-9, "{shift_trad}");
        assert!(
            (shift_paper - shift_trad).norm() < shift_trad.norm(),
            "{shift_paper} vs {shift_trad}"
        );
    }

    /// The largest relative error (absolute where the truth is 0, against the largest truth of
    /// the group) of the accelerometer estimate `est` against `truth`.
    fn worst_accelerometer_error(est: &AccelerometerErrors, truth: &AccelerometerErrors) -> f64 {
        let (x, y) = (est.values(), truth.values());
        let mut worst = 0.0f64;
        for group in [0..3, 3..6, 6..12] {
            let scale = y[group.clone()].iter().fold(0.0f64, |m, v| m.max(v.abs()));
            for i in group {
                let e = (x[i] - y[i]).abs() / if y[i] != 0.0 { y[i].abs() } else { scale };
                worst = worst.max(e);
            }
        }
        worst
    }

    fn worst_gyro_error(est: &GyroErrors, truth: &GyroErrors) -> f64 {
        use crate::model::coefficients::Quantity;
        Quantity::GYRO
            .iter()
            .map(|&q| ((est.value(q) - truth.value(q)) / truth.value(q)).abs())
            .filter(|e| e.is_finite())
            .fold(0.0, f64::max)
    }

    #[test]
    fn noiseless_runs_recover_gyro_and_accelerometer_coefficients_together() {
        // Issue 16: both methods, both alignments, two latitudes; the feedback of both sets of
        // estimates converges to round-off.
        for (lat, alignment) in [(58.0, Alignment::Reference), (-30.0, Alignment::Sensors)] {
            let mut spec = test_spec(120.0);
            spec.site = crate::model::site::test_site(lat);
            spec.alignment = alignment;
            spec.alignment_samples = 1000;
            spec.accelerometer = Some(accelerometer::test_truth(0.0));
            let exp = Experiment::new(&spec).unwrap();
            let noise = UnitNoise {
                sigma_index: 0,
                sigma_rad_s: 0.0,
                seed: 0,
            };
            let passes = exp.run_unit(&noise).unwrap();
            let truth = spec.accelerometer.unwrap().errors;
            let first = passes[0].accelerometer.unwrap();
            let last = passes.last().unwrap();
            let [paper, trad] = last.accelerometer.unwrap();
            let (e_paper, e_trad) = (
                worst_accelerometer_error(&paper, &truth),
                worst_accelerometer_error(&trad, &truth),
            );
            let e_first = worst_accelerometer_error(&first[0], &truth);
            assert!(
                e_paper < 1e-9,
                "lat {lat}: paper {e_paper:e} (first pass {e_first:e})"
            );
            assert!(e_trad < 1e-12, "lat {lat}: traditional {e_trad:e}");
            let gyro = last.method(Method::Paper).estimate(Solver::Vector).unwrap();
            let e_gyro = worst_gyro_error(&gyro.full.unwrap(), &spec.truth);
            assert!(e_gyro < 1e-9, "lat {lat}: paper gyros {e_gyro:e}");
        }
    }

    #[test]
    fn accelerometer_errors_leave_the_traditional_gyro_estimates_exactly_and_the_paper_s_nearly() {
        // The gyro draws do not change (own streams); the traditional method never sees the
        // accelerometers; the paper's gyro estimates move only at second order.
        let mut spec = test_spec(60.0);
        spec.iterations = 1;
        let noise = UnitNoise {
            sigma_index: 0,
            sigma_rad_s: 1e-7,
            seed: 2,
        };
        let ideal = Experiment::new(&spec).unwrap().run_unit(&noise).unwrap();
        spec.accelerometer = Some(accelerometer::test_truth(0.02 / 60.0));
        let with = Experiment::new(&spec).unwrap().run_unit(&noise).unwrap();
        for (a, b) in ideal.iter().zip(&with) {
            assert_eq!(
                a.method(Method::Traditional).estimates,
                b.method(Method::Traditional).estimates
            );
            let (x, y) = (
                a.method(Method::Paper)
                    .estimate(Solver::Vector)
                    .unwrap()
                    .full
                    .unwrap(),
                b.method(Method::Paper)
                    .estimate(Solver::Vector)
                    .unwrap()
                    .full
                    .unwrap(),
            );
            // The shift of each coefficient against the largest truth of its group.
            use crate::model::coefficients::Quantity;
            let group = |q: Quantity| -> &'static [Quantity] {
                match q.unit() {
                    crate::model::coefficients::DisplayUnit::Dimensionless => &Quantity::GYRO[0..3],
                    crate::model::coefficients::DisplayUnit::DegPerHour => &Quantity::GYRO[3..6],
                    _ => &Quantity::GYRO[9..15],
                }
            };
            let shift = Quantity::GYRO[..]
                .iter()
                .filter(|q| !Quantity::SCALAR[6..].contains(q))
                .map(|&q| {
                    let scale = group(q)
                        .iter()
                        .map(|&r| spec.truth.value(r).abs())
                        .fold(0.0, f64::max);
                    (y.value(q) - x.value(q)).abs() / scale
                })
                .fold(0.0, f64::max);
            assert!(shift > 0.0 && shift < 1e-3, "pass {}: {shift:e}", a.pass);
        }
    }

    #[test]
    fn velocity_random_walk_alone_scales_the_accelerometer_errors_and_leaves_traditional_gyros() {
        // Issue 16: ideal gyros, no accelerometer coefficients, VRW at 1x and 2x on the same
        // draws (common random numbers). The traditional accelerometer errors are linear in the
        // noise exactly, the paper's to the fit's precision; the traditional gyro estimates do
        // not move at all; the paper's move linearly in the VRW, through the transport-rate
        // terms of the tilt rows (docs/studies/accelerometers.md), and stay tiny.
        let mut spec = test_spec(60.0);
        spec.iterations = 0;
        spec.truth = GyroErrors::zero();
        let noise = UnitNoise {
            sigma_index: 0,
            sigma_rad_s: 0.0,
            seed: 5,
        };
        let run = |vrw: f64| {
            let mut spec = spec.clone();
            if vrw > 0.0 {
                let mut truth = accelerometer::test_truth(vrw);
                truth.errors = AccelerometerErrors::zero();
                spec.accelerometer = Some(truth);
            }
            Experiment::new(&spec)
                .unwrap()
                .run_unit(&noise)
                .unwrap()
                .remove(0)
        };
        let (ideal, one, two) = (run(0.0), run(0.02 / 60.0), run(0.04 / 60.0));
        for m in [0, 1] {
            let (a, b) = (
                one.accelerometer.unwrap()[m].values(),
                two.accelerometer.unwrap()[m].values(),
            );
            for i in 0..12 {
                assert!(
                    a[i] != 0.0,
                    "method {m}, {}",
                    accelerometer::COEFFICIENT_NAMES[i]
                );
                let ratio = b[i] / a[i];
                let tol = if m == 1 { 1e-9 } else { 1e-4 };
                assert!(
                    (ratio - 2.0).abs() < tol,
                    "method {m} {}: {ratio}",
                    accelerometer::COEFFICIENT_NAMES[i]
                );
            }
        }
        let gyro = |p: &PassOutcome, m: Method| {
            p.method(m).estimate(Solver::Vector).unwrap().full.unwrap()
        };
        assert_eq!(
            gyro(&ideal, Method::Traditional),
            gyro(&one, Method::Traditional)
        );
        assert_eq!(
            gyro(&ideal, Method::Traditional),
            gyro(&two, Method::Traditional)
        );
        use crate::model::coefficients::Quantity;
        let shift = |p: &PassOutcome| -> Vec<f64> {
            Quantity::GYRO
                .iter()
                .map(|&q| gyro(p, Method::Paper).value(q) - gyro(&ideal, Method::Paper).value(q))
                .collect()
        };
        let (s1, s2) = (shift(&one), shift(&two));
        let largest = s1.iter().fold(0.0f64, |m, x| m.max(x.abs()));
        assert!(largest > 0.0 && largest < 1e-6, "{s1:?}");
        for (q, (x, y)) in Quantity::GYRO.iter().zip(s1.iter().zip(&s2)) {
            if x.abs() > 1e-3 * largest {
                assert!((y / x - 2.0).abs() < 0.05, "{q}: {x:e} -> {y:e}");
            }
        }
    }
}
