//! One calibration experiment on a continuous table sequence (issue 17): systematic calibration
//! by a Kalman filter on the velocity errors ([`Method::Kalman`]), and the traditional method on
//! the dwell averages of the same record (a multi-position calibration), pass by pass with
//! feedback.
//!
//! SKELETON: the interface the engine and the store are written against; the numerics are
//! being filled in.

use nalgebra::Vector3;

use crate::model::accelerometer::{AccelerometerErrors, AccelerometerTruth};
use crate::model::calibration::Estimate;
use crate::model::coefficients::{GyroErrors, Quantity};
use crate::model::experiment::{RunError, UnitNoise};
use crate::model::spec::{ExperimentSpec, Method};
use crate::model::turntable::Orientation;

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

/// Everything fixed across the units of a sweep on a table sequence.
#[derive(Debug, Clone)]
pub struct SequenceExperiment {
    spec: ExperimentSpec,
    positions: Vec<Orientation>,
    steps: usize,
}

impl SequenceExperiment {
    /// The chain of one experiment on the sequence of `spec` (`spec.sequence` must be set).
    pub fn new(spec: &ExperimentSpec) -> Result<Self, RunError> {
        let Some(_seq) = &spec.sequence else {
            return Err(RunError::Scheme(
                "the static scheme runs in model::experiment, not on a table sequence",
            ));
        };
        if spec.methods.iter().any(|m| !Method::SEQUENCE.contains(m)) {
            return Err(RunError::Scheme(
                "a table sequence runs the Kalman filter and the traditional method only",
            ));
        }
        todo!("SequenceExperiment::new")
    }

    /// The dwell positions of the sequence, in order (the traditional method's orientations).
    pub fn positions(&self) -> &[Orientation] {
        &self.positions
    }

    /// Feedback passes.
    pub fn passes(&self) -> u32 {
        self.spec.passes()
    }

    /// IMU steps of one pass (the whole sequence).
    pub fn steps_per_run(&self) -> usize {
        self.steps
    }

    /// The true gyro coefficients.
    pub fn truth(&self) -> &GyroErrors {
        &self.spec.truth
    }

    /// The accelerometer truth, if the specification has one (else ideal accelerometers).
    pub fn accelerometer_truth(&self) -> Option<&AccelerometerTruth> {
        self.spec.accelerometer.as_ref()
    }

    /// One pass of unit `noise` with the estimates `used` fed back into the computer.
    pub fn run_pass(
        &self,
        _pass: u32,
        _noise: &UnitNoise,
        _used: &SequenceEstimates,
    ) -> Result<SequencePass, RunError> {
        todo!("SequenceExperiment::run_pass")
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
