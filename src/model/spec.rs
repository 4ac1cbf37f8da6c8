//! The specification of one calibration experiment: every parameter of one grid point of a
//! sweep, in internal units (radians, rad/s, seconds, sample counts), with no file format in it.
//!
//! [`crate::config`] builds one [`ExperimentSpec`] per grid point from the sweep file (and
//! validates it there, naming the file's keys); [`crate::model::experiment::Experiment::new`]
//! builds the chain from it. So the numerics can be built and tested without TOML, and grid
//! points of one sweep may differ in any parameter. The white-noise level is not part of the
//! specification: it comes with each unit of work ([`crate::model::experiment::UnitNoise`]),
//! because it is the sweep's primary axis and the streams scale with it.

use crate::model::accelerometer::AccelerometerTruth;
use crate::model::alignment::Alignment;
use crate::model::calibration::Solver;
use crate::model::coefficients::GyroErrors;
use crate::model::names::Named;
use crate::model::noise::NoiseModel;
use crate::model::site::Site;
use crate::model::table_sequence::{TableMotion, TableSequence};
use crate::model::turntable::Orientation;

/// Identification methods.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Method {
    /// From the navigation errors, through the inverse problem of the error model.
    Paper,
    /// From the time-averaged gyro outputs minus the known Earth rate.
    Traditional,
    /// Systematic calibration: a Kalman filter on the velocity errors of one continuous table
    /// sequence (issue 17, [`crate::model::sequence_experiment`]).
    Kalman,
}

impl Method {
    /// Every method, in the model's order (the order of the tables).
    pub const ALL: [Method; 3] = [Method::Paper, Method::Traditional, Method::Kalman];

    /// The methods of the paper's static scheme (twelve separate runs).
    pub const STATIC: [Method; 2] = [Method::Paper, Method::Traditional];

    /// The methods of a table sequence: the filter, and the traditional method on the dwell
    /// averages (a multi-position calibration).
    pub const SEQUENCE: [Method; 2] = [Method::Traditional, Method::Kalman];

    /// The spelling in files and tables.
    pub fn name(self) -> &'static str {
        self.spelling()
    }
}

impl Named for Method {
    const WHAT: &'static str = "method";
    const NAMES: &'static [(&'static str, Self)] = &[
        ("paper", Self::Paper),
        ("traditional", Self::Traditional),
        ("kalman", Self::Kalman),
    ];
}

impl std::fmt::Display for Method {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

/// How the table moves the IMU during a calibration.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Scheme {
    /// The paper's: separate static runs, one per orientation (methods paper, traditional).
    #[default]
    Static,
    /// One continuous table sequence (methods kalman, traditional on the dwell averages).
    Sequence,
}

impl Scheme {
    /// The methods that run on this scheme.
    pub fn methods(self) -> &'static [Method] {
        match self {
            Self::Static => &Method::STATIC,
            Self::Sequence => &Method::SEQUENCE,
        }
    }
}

impl Named for Scheme {
    const WHAT: &'static str = "table scheme";
    const NAMES: &'static [(&'static str, Self)] =
        &[("static", Self::Static), ("sequence", Self::Sequence)];
}

/// Which estimate is fed back into the computer between passes.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Feedback {
    /// All twelve coefficients of the vector solver (reaches round-off).
    Vector,
    /// The nine scalar quantities of the configured solver with a symmetric `N_d` (stalls where
    /// the truth has an antisymmetric part; kept to show it). With `solver = "vector"` this is
    /// the vector estimate, as for `Vector`.
    Scalar,
}

impl Named for Feedback {
    const WHAT: &'static str = "feedback";
    const NAMES: &'static [(&'static str, Self)] =
        &[("vector", Self::Vector), ("scalar", Self::Scalar)];
}

/// The settings of the Kalman filter of systematic calibration
/// ([`crate::model::sequence_experiment`]).
#[derive(Debug, Clone, PartialEq)]
pub struct FilterSpec {
    /// Time between zero-velocity measurements (and filter time updates), s; a whole number
    /// of IMU steps.
    pub measurement_interval_s: f64,
    /// Priors and measurement noise.
    pub priors: FilterPriors,
}

/// The Kalman filter's priors (initial standard deviations of its states) and its zero-velocity
/// measurement noise. The filter must not know the truth: the defaults are generous where the
/// truth is unknown (a sensor of unknown grade); a study of sensors of known grade sets them to
/// that grade (`[kalman]` in the sweep file), which is what keeps the filter's own std
/// consistent with the Monte Carlo spread (see [`crate::model::sequence_experiment`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FilterPriors {
    /// Initial attitude std, rad: the table's orientation is known (reference alignment), so
    /// only a floor that keeps `P0` positive definite.
    pub attitude_rad: f64,
    /// Initial velocity std, m/s: the table is at rest.
    pub velocity_m_s: f64,
    /// Gyro bias std, rad/s: 1 deg/h, 30 times the paper's largest bias.
    pub gyro_bias_rad_s: f64,
    /// Std of every `N_g` entry: 0.05, twice the paper's 2.3 % scale factors.
    pub gyro_n: f64,
    /// Accelerometer bias std, m/s^2: 1 milli-g, 20 times a navigation-grade bias.
    pub accelerometer_bias_m_s2: f64,
    /// Std of every `N_a` entry: 1e-2 (10 000 ppm / 2000 arcsec).
    pub accelerometer_n: f64,
    /// Zero-velocity measurement std, m/s. The table is still and has no lever arm, so the
    /// computed velocity *is* the velocity error, without measurement noise; `R` only keeps the
    /// update well posed. 1e-6 m/s is far below what a navigation-grade VRW (0.01 m/s/sqrt(h) =
    /// 1.7e-4 m/s/sqrt(s)) adds over one interval, so it neither loses information nor makes
    /// the filter measurably conservative.
    pub zupt_m_s: f64,
}

impl Default for FilterPriors {
    fn default() -> Self {
        Self {
            attitude_rad: 1e-8,
            velocity_m_s: 1e-6,
            gyro_bias_rad_s: crate::model::units::deg_per_h_to_rad_per_s(1.0),
            gyro_n: 0.05,
            accelerometer_bias_m_s2: 9.80665e-3,
            accelerometer_n: 1e-2,
            zupt_m_s: 1e-6,
        }
    }
}

/// One continuous table sequence and its filter: the scheme of systematic calibration, instead
/// of the static runs of [`ExperimentSpec::orientations`].
#[derive(Debug, Clone, PartialEq)]
pub struct SequenceSpec {
    /// The table's motion.
    pub sequence: TableSequence,
    /// The Kalman filter.
    pub filter: FilterSpec,
}

impl SequenceSpec {
    /// The orientations of the sequence's dwells, in order.
    ///
    /// # Panics
    /// If the sequence cannot run ([`TableMotion::new`] refuses it): validate it first.
    pub fn positions(&self) -> Vec<Orientation> {
        TableMotion::new(&self.sequence)
            .expect("a validated sequence")
            .positions()
            .iter()
            .map(|p| p.orientation)
            .collect()
    }
}

/// Every parameter of one experiment (one grid point), validated, in internal units.
#[derive(Debug, Clone, PartialEq)]
pub struct ExperimentSpec {
    /// Latitude, Earth rate, gravity, Earth radius.
    pub site: Site,
    /// The true gyro error coefficients (eq. 1).
    pub truth: GyroErrors,
    /// The accelerometer errors (`None`: ideal accelerometers, the paper's case).
    pub accelerometer: Option<AccelerometerTruth>,
    /// The table orientations of the static scheme, in order (one separate run each).
    pub orientations: Vec<Orientation>,
    /// A continuous table sequence instead of the static runs (`None`: the paper's static
    /// scheme).
    pub sequence: Option<SequenceSpec>,
    /// Gyro sample rate = integration rate, Hz.
    pub rate_hz: f64,
    /// How the computer's initial attitude is found.
    pub alignment: Alignment,
    /// Gyro samples of the alignment interval (simulated only with [`Alignment::Sensors`]).
    pub alignment_samples: usize,
    /// Length of the autonomous interval, s (the fit's time span).
    pub autonomous_s: f64,
    /// Gyro samples (= integration steps) of the autonomous interval.
    pub autonomous_samples: usize,
    /// Reset the computer's yaw to the table's at every step (the reduced model, eq. 6).
    pub yaw_reset: bool,
    /// The methods whose rows the tables keep (both are always computed).
    pub methods: Vec<Method>,
    /// The scalar solver of the configuration (the feedback's with [`Feedback::Scalar`]).
    pub solver: Solver,
    /// Degree of the Chebyshev approximation of `X(t)`.
    pub polynomial_degree: usize,
    /// Feedback passes after the first: passes are numbered `0..=iterations`.
    pub iterations: u32,
    /// Which estimate is fed back between passes.
    pub feedback: Feedback,
    /// The gyro noise besides the white noise of the unit (SI units).
    pub noise_model: NoiseModel,
    /// The sweep's master seed: every random stream derives from it.
    pub master_seed: u64,
    /// All grid points draw the same normals (their white noise differs by a factor only).
    pub common_random_numbers: bool,
}

impl ExperimentSpec {
    /// Integration step = gyro sample interval, s.
    pub fn dt(&self) -> f64 {
        1.0 / self.rate_hz
    }

    /// Feedback passes: `0..=iterations`.
    pub fn passes(&self) -> u32 {
        self.iterations + 1
    }

    /// The scheme: static runs, or the table sequence of [`Self::sequence`].
    pub fn scheme(&self) -> Scheme {
        match self.sequence {
            None => Scheme::Static,
            Some(_) => Scheme::Sequence,
        }
    }

    /// IMU steps of one run: of one orientation (the alignment interval included when
    /// simulated), or of the whole table sequence.
    pub fn steps_per_run(&self) -> usize {
        if let Some(s) = &self.sequence {
            return (s.sequence.duration_s() * self.rate_hz).round() as usize;
        }
        self.autonomous_samples
            + match self.alignment {
                Alignment::Sensors => self.alignment_samples,
                Alignment::Reference => 0,
            }
    }

    /// Runs of one pass: one per orientation, or the one sequence.
    pub fn runs_per_pass(&self) -> usize {
        match self.sequence {
            None => self.orientations.len(),
            Some(_) => 1,
        }
    }

    /// IMU steps of one unit: every run of every pass.
    pub fn steps_per_unit(&self) -> u64 {
        u64::from(self.passes()) * (self.runs_per_pass() * self.steps_per_run()) as u64
    }

    /// Runs of one unit (every pass): what the progress counts.
    pub fn tasks_per_unit(&self) -> u64 {
        u64::from(self.passes()) * self.runs_per_pass() as u64
    }
}

/// A specification for the model's own tests: the paper's experiment (section 3) at 100 Hz.
#[cfg(test)]
pub(crate) fn test_spec(autonomous_s: f64) -> ExperimentSpec {
    use crate::model::coefficients::Misalignment;
    use crate::model::units::{deg_per_h_to_rad_per_s, deg_to_rad};
    ExperimentSpec {
        site: crate::model::site::test_site(58.0),
        truth: GyroErrors {
            scale_factor: [0.02297554, 0.0229639, 0.02293191],
            bias_rad_s: [0.0124, -0.0041, 0.0351].map(deg_per_h_to_rad_per_s),
            misalignment_rad: Misalignment {
                xy: deg_to_rad(-0.00025),
                yx: deg_to_rad(0.0145),
                zx: deg_to_rad(0.0145),
                xz: deg_to_rad(-0.0426),
                yz: deg_to_rad(-0.0142),
                zy: deg_to_rad(-0.0142),
            },
        },
        accelerometer: None,
        orientations: crate::model::turntable::standard_orientations(),
        sequence: None,
        rate_hz: 100.0,
        alignment: Alignment::Reference,
        alignment_samples: 0,
        autonomous_s,
        autonomous_samples: (autonomous_s * 100.0).round() as usize,
        yaw_reset: true,
        methods: Method::STATIC.to_vec(),
        solver: Solver::ClosedForm,
        polynomial_degree: 10,
        iterations: 3,
        feedback: Feedback::Vector,
        noise_model: NoiseModel::white(),
        master_seed: 1,
        common_random_numbers: true,
    }
}
