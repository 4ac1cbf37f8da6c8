//! The sweep file as written: serde types that mirror the TOML exactly (unknown keys rejected,
//! defaults filled in). The manifest records this resolved form, and its canonical TOML text is
//! hashed into the run's identity, so its serialisation must not change without a reason.
//! Enumerated values are spelled as [`crate::model::names::Named`] says ([`super::named`]).

use serde::{Deserialize, Serialize};

use super::named;
use crate::model::alignment::Alignment;
use crate::model::calibration::Solver;
use crate::model::spec::{Feedback, Method};
use crate::model::turntable::NavAxis;

/// The sweep file as written.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawConfig {
    pub name: String,
    pub site: RawSite,
    pub truth: RawTruth,
    #[serde(default)]
    pub table: RawTable,
    pub imu: RawImu,
    pub run: RawRun,
    pub identification: RawIdentification,
    pub noise: RawNoise,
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

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawSite {
    pub latitude_deg: f64,
    pub earth_rate_deg_per_h: f64,
    pub gravity_m_s2: f64,
    pub earth_radius_m: f64,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawTruth {
    pub scale_factor: [f64; 3],
    pub bias_deg_per_h: [f64; 3],
    pub misalignment_deg: RawMisalignment,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawMisalignment {
    pub xy: f64,
    pub yx: f64,
    pub zx: f64,
    pub xz: f64,
    pub yz: f64,
    pub zy: f64,
}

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
}

/// The name of the paper's twelve-orientation set.
pub const STANDARD_SET: &str = "standard";

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(untagged)]
pub enum RawOrientations {
    /// [`STANDARD_SET`] or the name of a set of `[table.sets]`.
    Named(String),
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
    pub rotations: Vec<RawRotation>,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawRotation {
    #[serde(with = "named")]
    pub axis: NavAxis,
    pub angle_deg: f64,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawImu {
    pub rate_hz: f64,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawRun {
    #[serde(default = "default_alignment", with = "named")]
    pub alignment: Alignment,
    #[serde(default)]
    pub alignment_s: f64,
    pub autonomous_s: f64,
    #[serde(default = "yes")]
    pub yaw_reset: bool,
}

fn default_alignment() -> Alignment {
    Alignment::Reference
}

fn yes() -> bool {
    true
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawIdentification {
    #[serde(default = "all_methods", with = "named::list")]
    pub methods: Vec<Method>,
    #[serde(default = "default_solver", with = "named")]
    pub solver: Solver,
    pub polynomial_degree: usize,
    pub iterations: u32,
    #[serde(default = "default_feedback", with = "named")]
    pub feedback: Feedback,
}

fn all_methods() -> Vec<Method> {
    Method::ALL.to_vec()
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
    Log { from: f64, to: f64, points: u32 },
    List(Vec<f64>),
}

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
    pub seeds: u32,
    pub master_seed: u64,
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
    All(f64),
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
