//! Initial conditions of the autonomous interval: the paper splits each run into alignment time
//! and autonomous time.
//!
//! * `reference` (default): the computer starts from the table's known attitude with zero
//!   velocity and position errors, so `X(0) = 0`; the alignment interval is not simulated.
//! * `sensors`: analytic coarse alignment over `alignment_s` from the averaged sensors (TRIAD with
//!   the specific force as the primary vector): up from the mean accelerometer output, east along
//!   `omega x f` from the mean compensated gyro output, north completing the triad. The
//!   accelerometers are ideal, so levelling is exact and the only error is the heading error that
//!   the gyro drift causes: a rotation about Up by `atan2(-d_e, U_n + d_n)` for a mean residual
//!   drift `d` (navigation axes). With the yaw reset it is removed after the first step; without
//!   it, it enters the run.

use nalgebra::{Matrix3, Vector3};
use serde::{Deserialize, Serialize};

use crate::site::{EAST, NORTH, Site};

/// How the computer's initial attitude is found.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Alignment {
    Reference,
    Sensors,
}

/// The attitude error `E_0 - I` left by coarse alignment, for the mean residual drift `drift_nav`
/// (compensated gyro output minus the true rate, navigation axes) over the alignment interval.
pub fn coarse_alignment_error(site: &Site, drift_nav: &Vector3<f64>) -> Matrix3<f64> {
    // Estimated east in true navigation axes: normalise((u + d) x up) = (-d_e, 0, U_n + d_n)/r.
    let a = site.u_north() + drift_nav[NORTH];
    let c = drift_nav[EAST];
    let r = a.hypot(c);
    // E_0 = [[p, 0, q], [0, 1, 0], [-q, 0, p]] with p = a/r, q = c/r; p - 1 without cancellation.
    let q = c / r;
    let pm1 = -c * c / (r * (r + a));
    Matrix3::new(pm1, 0.0, q, 0.0, 0.0, 0.0, -q, 0.0, pm1)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::output_errors::attitude_error;
    use crate::units::{deg_per_h_to_rad_per_s, deg_to_rad};

    #[test]
    fn heading_error_is_east_drift_over_horizontal_earth_rate() {
        let site = Site {
            latitude_rad: deg_to_rad(58.0),
            earth_rate_rad_s: deg_per_h_to_rad_per_s(15.041),
            gravity_m_s2: 9.81,
            earth_radius_m: 6378137.0,
        };
        let d = Vector3::new(1e-8, 5e-8, 2e-7);
        let e0 = coarse_alignment_error(&site, &d);
        let eps = attitude_error(&e0);
        let expected = (d[EAST]).atan2(site.u_north() + d[NORTH]);
        assert!((eps.y - expected).abs() < 1e-18, "{eps} vs {expected}");
        assert!(eps.x.abs() < 1e-20 && eps.z.abs() < 1e-20);
        // No drift, no error.
        assert_eq!(
            coarse_alignment_error(&site, &Vector3::zeros()),
            Matrix3::zeros()
        );
    }
}
