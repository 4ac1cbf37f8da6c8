//! The traditional method on the dwell averages of a sequence: a multi-position calibration of
//! the gyros ([`calibration::estimate`] with every solver that the dwell positions allow) and of
//! the accelerometers ([`accelerometer::calibrate`]), from the same record as the filter.

use nalgebra::Vector3;

use crate::model::accelerometer::{self, AccelerometerErrors};
use crate::model::calibration::{self, Solver};
use crate::model::experiment::RunError;
use crate::model::navigator::Compensation;
use crate::model::site::Site;
use crate::model::spec::Method;
use crate::model::turntable::Orientation;

use super::{DwellCalibration, SequenceEstimates};

/// The mean raw sensor errors of one dwell (body axes): gyros rad/s, accelerometers m/s^2.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(super) struct DwellMeans {
    pub gyro: Vector3<f64>,
    pub accelerometer: Vector3<f64>,
}

/// The traditional calibration of one pass from the dwells' means, with the estimates `used`
/// compensating the outputs: per position the averaged compensated output minus the known Earth
/// rate (gravity) is the residual, rebuilt into the total with the estimate in use exactly as
/// the static chain does ([`Compensation::reconstruct`]).
pub(super) fn calibrate(
    site: &Site,
    positions: &[Orientation],
    solvers: &[Solver],
    with_accelerometers: bool,
    pass: u32,
    used: &SequenceEstimates,
    means: &[DwellMeans],
) -> Result<DwellCalibration, RunError> {
    let method = Method::Traditional.name();
    let singular = |k: usize| {
        move |source| RunError::Compensation {
            orientation: k as u32 + 1,
            pass,
            method,
            source,
        }
    };
    let mut drifts_body = Vec::with_capacity(positions.len());
    let mut forces = Vec::with_capacity(positions.len());
    for (k, (o, mean)) in positions.iter().zip(means).enumerate() {
        let omega_k = o.earth_rate_body(site);
        let residual = Compensation::new(&used.traditional, &omega_k)
            .map_err(singular(k))?
            .residual(&mean.gyro);
        drifts_body.push(Compensation::reconstruct(
            &used.traditional,
            &residual,
            &omega_k,
        ));
        let e = &used.traditional_accelerometer;
        let f_k = accelerometer::specific_force_body(o, site);
        let residual = Compensation::from_parts(&e.n_matrix(), &e.bias(), &f_k)
            .map_err(singular(k))?
            .residual(&mean.accelerometer);
        forces.push(Compensation::reconstruct_parts(
            &e.n_matrix(),
            &e.bias(),
            &residual,
            &f_k,
        ));
    }
    let estimates = solvers
        .iter()
        .map(|&s| calibration::estimate(s, site, positions, &drifts_body))
        .collect::<Result<Vec<_>, _>>()
        .map_err(|source| RunError::Calibration {
            pass,
            method,
            source,
        })?;
    let n_d: Vec<_> = positions.iter().map(|o| o.n_d(site)).collect();
    let accelerometer = if with_accelerometers {
        accelerometer::calibrate(site, positions, &forces).map_err(|source| {
            RunError::AccelerometerCalibration {
                pass,
                method,
                source,
            }
        })?
    } else {
        AccelerometerErrors::zero()
    };
    Ok(DwellCalibration {
        s_d: calibration::scalar_products(site, &n_d, &drifts_body),
        drifts_body,
        estimates,
        accelerometer,
    })
}
