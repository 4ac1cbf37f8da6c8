//! The sweep file as written: serde types that mirror the TOML exactly (unknown keys rejected,
//! defaults filled in). The manifest records this resolved form, and its canonical TOML text is
//! hashed into the run's identity, so its serialisation must not change without a reason.
//! Enumerated values are spelled as [`crate::model::names::Named`] says ([`super::named`]).

use serde::{Deserialize, Serialize};

use super::named;
use crate::model::alignment::Alignment;
use crate::model::calibration::Solver;
use crate::model::spec::{Feedback, Method, Scheme};
use crate::model::table_sequence::{AxisFrame, TurnProfile};
use crate::model::turntable::NavAxis;

/// The sweep file as written.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawConfig {
    /// The sweep's name: the default output folder `results/<name>/`.
    pub name: String,
    /// `[site]`: where the table stands.
    pub site: RawSite,
    /// `[truth]`: the gyro errors the simulation applies.
    pub truth: RawTruth,
    /// `[table]`: the orientations of the rotation table.
    #[serde(default)]
    pub table: RawTable,
    /// `[imu]`: the sampling of the gyro outputs.
    pub imu: RawImu,
    /// `[run]`: alignment and autonomous durations of each orientation run.
    pub run: RawRun,
    /// `[identification]`: methods, solver, fit and feedback.
    pub identification: RawIdentification,
    /// `[noise]`: the noise grid, seeds and the noise processes.
    pub noise: RawNoise,
    /// `[kalman]`: the filter of method `"kalman"` on a table sequence (absent: its defaults).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub kalman: Option<RawKalman>,
    /// Extra sweep axes (`[[axis]]`): the grid is the product of the sigma grid and these.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub axis: Vec<RawAxis>,
}

/// One sweep axis beyond sigma: its keys get each step's values in turn.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawAxis {
    /// Names the table column `axis_<name>`.
    pub name: String,
    /// Dotted paths of keys present in the file (array elements by index:
    /// `truth.scale_factor.0`, `noise.white_correlation.0.1`).
    pub keys: Vec<String>,
    /// The steps: one value for every key, or a tuple of one value per key.
    pub values: Vec<RawStep>,
}

/// One value of an axis as written: of the type of the key it sets.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(untagged)]
pub enum AxisValue {
    /// `true` or `false`.
    Bool(bool),
    /// A number (an integer key takes a whole number).
    Number(f64),
    /// A string: an enumerated value (`"sensors"`) or the name of an orientation set.
    Text(String),
}

impl std::fmt::Display for AxisValue {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Self::Bool(b) => write!(f, "{b}"),
            Self::Number(x) => write!(f, "{x}"),
            Self::Text(s) => write!(f, "{s:?}"),
        }
    }
}

/// One step of an axis as written: a value for all its keys, or one value per key.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(untagged)]
pub enum RawStep {
    /// Every key of the axis gets this value.
    One(AxisValue),
    /// Key `k` of the axis gets element `k`.
    Tuple(Vec<AxisValue>),
}

/// `[site]`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawSite {
    /// Geodetic latitude, deg (north positive).
    pub latitude_deg: f64,
    /// The Earth's rotation rate, deg/h.
    pub earth_rate_deg_per_h: f64,
    /// The magnitude of gravity, m/s^2.
    pub gravity_m_s2: f64,
    /// The Earth's radius, m.
    pub earth_radius_m: f64,
}

/// `[truth]`: the gyro error model of eq. (1).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawTruth {
    /// Scale-factor errors of gyros x, y, z (dimensionless fractions).
    pub scale_factor: [f64; 3],
    /// Biases (zero offsets) of gyros x, y, z, deg/h.
    pub bias_deg_per_h: [f64; 3],
    /// The six misalignment angles, deg.
    pub misalignment_deg: RawMisalignment,
    /// `[truth.accelerometer]`: accelerometer errors (issue 16); absent: ideal accelerometers.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub accelerometer: Option<RawAccelerometer>,
}

/// `[truth.accelerometer]`: the twelve coefficients (same structure and signs as the gyros'
/// eq. 1) and the white noise, in navigation-grade units; every key defaults to zero.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawAccelerometer {
    /// b_x, b_y, b_z, micro-g (g0 = 9.80665 m/s^2).
    #[serde(default)]
    pub bias_ug: [f64; 3],
    /// dk_x, dk_y, dk_z, ppm.
    #[serde(default)]
    pub scale_factor_ppm: [f64; 3],
    /// v_ij, arcsec.
    #[serde(default)]
    pub misalignment_arcsec: RawMisalignment,
    /// Velocity random walk, m/s/sqrt(h) (IEEE Std 1293).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub vrw_m_s_sqrt_h: Option<PerAxis>,
    /// Velocity random walk as a noise density, micro-g/sqrt(Hz) (IEEE Std 1293).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub vrw_ug_sqrt_hz: Option<PerAxis>,
}

/// The misalignment angles, deg: `ab` couples the rate about body axis `b` into gyro `a`
/// with the signs of the matrix N_d of eq. (1) (`model::coefficients`).
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawMisalignment {
    /// Rate about y seen by gyro x.
    pub xy: f64,
    /// Rate about x seen by gyro y.
    pub yx: f64,
    /// Rate about x seen by gyro z.
    pub zx: f64,
    /// Rate about z seen by gyro x.
    pub xz: f64,
    /// Rate about z seen by gyro y.
    pub yz: f64,
    /// Rate about y seen by gyro z.
    pub zy: f64,
}

/// `[table]`.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawTable {
    /// `"standard"`, the name of one of [`Self::sets`], or an explicit list.
    #[serde(default)]
    pub orientations: RawOrientations,
    /// Named orientation sets (`[table.sets]`, `name = [ { rotations = [...] }, ... ]`), which
    /// `orientations` (and an axis over it) may name.
    #[serde(default, skip_serializing_if = "std::collections::BTreeMap::is_empty")]
    pub sets: std::collections::BTreeMap<String, Vec<RawOrientation>>,
    /// `"static"` (default: the orientations, one separate run each) or `"sequence"` (one
    /// continuous run through [`Self::sequence`]).
    /// (Absent is static; kept as written, so that an axis may sweep a key the file gives.)
    #[serde(
        default,
        with = "named::option",
        skip_serializing_if = "Option::is_none"
    )]
    pub scheme: Option<Scheme>,
    /// The table sequence: a named one (`"nineteen-position"`) or its steps
    /// (`[[table.sequence]]`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub sequence: Option<RawSequence>,
    /// The orientation at the start of the sequence (default: the named sequence's start, or
    /// body axes along north, up, east for steps).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub start: Option<RawOrientation>,
    /// The mean rate of the named sequence's turns, deg/s.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub turn_rate_deg_s: Option<f64>,
    /// The rate profile of the named sequence's turns: `"smooth"` or `"constant"`.
    #[serde(
        default,
        with = "named::option",
        skip_serializing_if = "Option::is_none"
    )]
    pub turn_profile: Option<TurnProfile>,
    /// The dwell before, between and after the named sequence's turns, s.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub dwell_s: Option<f64>,
}

impl RawTable {
    /// The scheme (absent: static).
    pub fn scheme(&self) -> Scheme {
        self.scheme.unwrap_or_default()
    }
}

/// The name of the 19-position sequence.
pub const NINETEEN_POSITION: &str = "nineteen-position";

/// A table sequence as written: a name or the steps.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(untagged)]
pub enum RawSequence {
    /// [`NINETEEN_POSITION`].
    Named(String),
    /// `[[table.sequence]]`: the steps in order.
    Steps(Vec<RawSequenceStep>),
}

/// One step of `[[table.sequence]]`: a turn (`turn` or `axis`, `angle_deg`, `rate_deg_s`) or a
/// dwell (`dwell_s` alone).
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawSequenceStep {
    /// A signed axis by name: `"+x"`, `"-y"`, ... (of `frame`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub turn: Option<String>,
    /// Or the axis as a vector (of `frame`), any nonzero length.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub axis: Option<[f64; 3]>,
    /// `"body"` (default: the axis turns with the IMU) or `"table"` (fixed in north, up, east).
    #[serde(
        default,
        with = "named::option",
        skip_serializing_if = "Option::is_none"
    )]
    pub frame: Option<AxisFrame>,
    /// The signed angle of the turn, deg (right-handed about the axis).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub angle_deg: Option<f64>,
    /// The mean rate of the turn, deg/s.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub rate_deg_s: Option<f64>,
    /// `"smooth"` (default) or `"constant"`.
    #[serde(
        default,
        with = "named::option",
        skip_serializing_if = "Option::is_none"
    )]
    pub profile: Option<TurnProfile>,
    /// A dwell of this many seconds (alone in its step).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub dwell_s: Option<f64>,
}

/// `[kalman]`: the Kalman filter of systematic calibration.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawKalman {
    /// Time between zero-velocity measurements, s (a whole number of IMU samples).
    #[serde(default = "default_measurement_interval")]
    pub measurement_interval_s: f64,
    /// Prior std of the attitude error, arcsec (absent: 1e-8 rad, the table's known start).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub prior_attitude_arcsec: Option<f64>,
    /// Prior std of the velocity error, m/s (absent: 1e-6, at rest).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub prior_velocity_m_s: Option<f64>,
    /// Prior std of each gyro bias, deg/h (absent: 1).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub prior_gyro_bias_deg_h: Option<f64>,
    /// Prior std of each entry of the gyros' `N` (scale factors and misalignments), ppm
    /// (absent: 50 000).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub prior_gyro_matrix_ppm: Option<f64>,
    /// Prior std of each accelerometer bias, micro-g (absent: 1000).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub prior_accelerometer_bias_ug: Option<f64>,
    /// Prior std of each entry of the accelerometers' `N`, ppm (absent: 10 000).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub prior_accelerometer_matrix_ppm: Option<f64>,
    /// Std of the zero-velocity measurement, m/s (absent: 1e-6).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub zupt_std_m_s: Option<f64>,
}

impl Default for RawKalman {
    fn default() -> Self {
        Self {
            measurement_interval_s: default_measurement_interval(),
            prior_attitude_arcsec: None,
            prior_velocity_m_s: None,
            prior_gyro_bias_deg_h: None,
            prior_gyro_matrix_ppm: None,
            prior_accelerometer_bias_ug: None,
            prior_accelerometer_matrix_ppm: None,
            zupt_std_m_s: None,
        }
    }
}

fn default_measurement_interval() -> f64 {
    0.1
}

/// The name of the paper's twelve-orientation set.
pub const STANDARD_SET: &str = "standard";

/// The orientation set: a named one or an explicit list.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(untagged)]
pub enum RawOrientations {
    /// [`STANDARD_SET`] or the name of a set of `[table.sets]`.
    Named(String),
    /// An explicit list of orientations.
    List(Vec<RawOrientation>),
}

impl Default for RawOrientations {
    fn default() -> Self {
        Self::Named(STANDARD_SET.to_string())
    }
}

/// One orientation as a sequence of rotations about navigation axes: `C_b^n = R_1 R_2 ...`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawOrientation {
    /// The rotations, applied in order.
    pub rotations: Vec<RawRotation>,
}

/// A rotation about a navigation axis.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawRotation {
    /// The axis (`"E"`, `"N"` or `"Up"`).
    #[serde(with = "named")]
    pub axis: NavAxis,
    /// The angle, deg (right-handed about the axis).
    pub angle_deg: f64,
}

/// `[imu]`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawImu {
    /// The sample rate of the gyro outputs, Hz.
    pub rate_hz: f64,
}

/// `[run]`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawRun {
    /// How the computer's initial attitude is found: `"reference"` or `"sensors"` (coarse).
    #[serde(default = "default_alignment", with = "named")]
    pub alignment: Alignment,
    /// Duration of the coarse alignment, s (with `alignment = "sensors"`).
    #[serde(default)]
    pub alignment_s: f64,
    /// Duration of the autonomous navigation of each orientation, s (the static scheme's;
    /// unused by a table sequence).
    #[serde(default)]
    pub autonomous_s: f64,
    /// Whether the computer resets its yaw error (the paper's reduced model).
    #[serde(default = "yes")]
    pub yaw_reset: bool,
}

fn default_alignment() -> Alignment {
    Alignment::Reference
}

fn yes() -> bool {
    true
}

/// `[identification]`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawIdentification {
    /// The calibration methods to run (absent: every method of the scheme, `"paper"` and
    /// `"traditional"` on the static scheme, `"traditional"` and `"kalman"` on a sequence).
    #[serde(
        default,
        with = "named::option_list",
        skip_serializing_if = "Option::is_none"
    )]
    pub methods: Option<Vec<Method>>,
    /// The solver of the paper's method (default: the closed forms (11)).
    #[serde(default = "default_solver", with = "named")]
    pub solver: Solver,
    /// Degree of the Chebyshev polynomial fitted to X(t).
    pub polynomial_degree: usize,
    /// Feedback passes after the first.
    pub iterations: u32,
    /// What is fed back between passes.
    #[serde(default = "default_feedback", with = "named")]
    pub feedback: Feedback,
}

fn default_solver() -> Solver {
    Solver::ClosedForm
}

fn default_feedback() -> Feedback {
    Feedback::Vector
}

/// A noise grid: a log-spaced range or an explicit list.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(untagged)]
pub enum RawGrid {
    /// `points` values from `from` to `to`, evenly spaced in log scale.
    Log {
        /// The first value.
        from: f64,
        /// The last value.
        to: f64,
        /// How many values.
        points: u32,
    },
    /// The values as listed.
    List(Vec<f64>),
}

/// `[noise]`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawNoise {
    /// Per-sample standard deviation at `imu.rate_hz`, rad/s.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub sigma_rad_s: Option<RawGrid>,
    /// Angle random walk, rad/sqrt(s) (IEEE Std 952); `sigma = arw sqrt(rate_hz)`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub arw_rad_sqrt_s: Option<RawGrid>,
    /// Angle random walk, deg/sqrt(h) (IEEE Std 952); `sigma = arw (pi/180)/60 sqrt(rate_hz)`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub arw_deg_sqrt_h: Option<RawGrid>,
    /// Monte Carlo seeds per grid point.
    pub seeds: u32,
    /// The seed from which every stream of the sweep is derived.
    pub master_seed: u64,
    /// Whether every grid point reuses the same standard normals for a seed.
    #[serde(default = "yes")]
    pub common_random_numbers: bool,
    /// Correlation matrix of the three axes' white noise (rows x, y, z); default: identity.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub white_correlation: Option<[[f64; 3]; 3]>,
    /// Bias instability as a first-order Gauss-Markov process.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub bias_instability: Option<RawBiasInstability>,
    /// Rate random walk K, deg/h/sqrt(h).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub rrw_deg_per_h_sqrt_h: Option<PerAxis>,
    /// Quantization noise coefficient Q, arcsec (angle quantum sqrt(12) Q).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub quantization_arcsec: Option<PerAxis>,
}

/// A value for every gyro axis, or one for all three.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(untagged)]
pub enum PerAxis {
    /// One value for all three axes.
    All(f64),
    /// The values of axes x, y, z.
    Each([f64; 3]),
}

impl PerAxis {
    /// The values of axes x, y, z.
    pub fn values(&self) -> [f64; 3] {
        match *self {
            Self::All(v) => [v; 3],
            Self::Each(v) => v,
        }
    }
}

/// Bias instability (first-order Gauss-Markov), in IEEE Std 952 units.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawBiasInstability {
    /// Stationary standard deviation, deg/h.
    pub sigma_deg_per_h: PerAxis,
    /// Correlation time, s.
    pub tau_s: PerAxis,
}
