//! The IMU record along a table sequence: per sample, the raw sensor errors (output minus the
//! true mean input of the sample), with the truth's systematic part at the sample's own rate and
//! specific force and the noise processes of [`crate::model::imu`] and
//! [`crate::model::accelerometer`].
//!
//! The resting records of the static chain hold one constant true rate; here it changes every
//! sample, so the systematic part `N omega(t) + b` is formed per sample from the exact mean input
//! ([`crate::model::table_sequence::TableMotion::angle_increment`] over the sample interval), and
//! the resting records serve only as the noise generators (their own systematic part is unused):
//! the gyro record with a zero truth ([`GyroRecord::next_noise_of`] rounds the actual output when
//! the noise model quantizes), the accelerometer record for its unit normals.

use nalgebra::{Matrix3, Vector3};

use crate::model::accelerometer::{AccelerometerRecord, AccelerometerTruth};
use crate::model::coefficients::GyroErrors;
use crate::model::imu::GyroRecord;
use crate::model::noise::NoiseModel;
use crate::model::site::Site;
use crate::model::streams::StreamKey;
use crate::model::turntable::Orientation;

/// The accelerometers of a record: the truth's matrix and bias, and the noise generator.
#[derive(Debug, Clone)]
struct Accelerometers {
    n: Matrix3<f64>,
    bias: Vector3<f64>,
    sigma: Vector3<f64>,
    noise: AccelerometerRecord,
}

/// One unit's record along the sequence, regenerated from its keys in every pass.
#[derive(Debug, Clone)]
pub(super) struct SequenceRecord {
    gyro_n: Matrix3<f64>,
    gyro_bias: Vector3<f64>,
    sigma_rad_s: f64,
    gyro_noise: GyroRecord,
    /// `None`: ideal accelerometers (no errors, no draws).
    accelerometers: Option<Accelerometers>,
}

/// The keys of a unit's two streams (gyros, accelerometers).
#[derive(Debug, Clone, Copy)]
pub(super) struct RecordKeys {
    pub gyro: StreamKey,
    pub accelerometer: StreamKey,
}

impl SequenceRecord {
    /// The record of the truths `gyro` and `accelerometer` with the per-sample white gyro noise
    /// `sigma_rad_s`, the other gyro noise of `model`, at the sample interval `dt`.
    #[allow(clippy::too_many_arguments)] // the parts of a resting record, and the keys
    pub fn new(
        gyro: &GyroErrors,
        accelerometer: Option<&AccelerometerTruth>,
        start: &Orientation,
        site: &Site,
        sigma_rad_s: f64,
        model: &NoiseModel,
        dt: f64,
        keys: RecordKeys,
    ) -> Self {
        Self {
            gyro_n: gyro.n_matrix(),
            gyro_bias: gyro.bias(),
            sigma_rad_s,
            gyro_noise: GyroRecord::with_model(
                &GyroErrors::zero(),
                start,
                site,
                sigma_rad_s,
                model,
                dt,
                keys.gyro,
            ),
            accelerometers: accelerometer.map(|truth| {
                let noise = AccelerometerRecord::new(truth, start, site, dt, keys.accelerometer);
                Accelerometers {
                    n: truth.errors.n_matrix(),
                    bias: truth.errors.bias(),
                    sigma: Vector3::from(noise.sigma_m_s2()),
                    noise,
                }
            }),
        }
    }

    /// The next sample's raw errors `(d_omega, d_f)` (body axes, rad/s and m/s^2) for its true
    /// mean rate `omega` and specific force `force`. Draws: the gyros' white normals, then their
    /// other processes, then the accelerometers' normals, each from its own stream, none where a
    /// noise is absent.
    #[inline(always)]
    pub fn next(
        &mut self,
        omega: &Vector3<f64>,
        force: &Vector3<f64>,
    ) -> (Vector3<f64>, Vector3<f64>) {
        let systematic = self.gyro_n * omega + self.gyro_bias;
        let d_omega = if self.gyro_noise.is_white() && self.sigma_rad_s == 0.0 {
            systematic
        } else {
            let n = self.gyro_noise.next_noise_of(&(omega + systematic));
            systematic + n.white * self.sigma_rad_s + n.other
        };
        let d_f = match &mut self.accelerometers {
            None => Vector3::zeros(),
            Some(a) => {
                let systematic = a.n * force + a.bias;
                if a.noise.is_noisy() {
                    systematic + a.sigma.component_mul(&a.noise.next_normals())
                } else {
                    systematic
                }
            }
        };
        (d_omega, d_f)
    }
}
