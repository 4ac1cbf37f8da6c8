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

/// One sweep axis beyond sigma: every key gets each value in turn.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawAxis {
    /// Names the table column `axis_<name>`.
    pub name: String,
    /// Dotted paths of numeric `noise.*` parameters present in the file (array elements by
    /// index: `noise.white_correlation.0.1`); all receive the same value.
    pub keys: Vec<String>,
    pub values: Vec<f64>,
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

#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawMisalignment {
    pub xy: f64,
    pub yx: f64,
    pub zx: f64,
    pub xz: f64,
    pub yz: f64,
    pub zy: f64,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawTable {
    /// `"standard"` or an explicit list.
    #[serde(default)]
    pub orientations: RawOrientations,
}

impl Default for RawTable {
    fn default() -> Self {
        Self {
            orientations: RawOrientations::Named(StandardSet::Standard),
        }
    }
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(untagged)]
pub enum RawOrientations {
    Named(StandardSet),
    List(Vec<RawOrientation>),
}

impl Default for RawOrientations {
    fn default() -> Self {
        Self::Named(StandardSet::Standard)
    }
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum StandardSet {
    Standard,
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
