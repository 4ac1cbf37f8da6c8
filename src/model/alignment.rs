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
//!   it, it enters the run. With accelerometer errors (issue 16) levelling is not exact: the
//!   tilt cancels the horizontal accelerometer error (`eps_e ~ d_a_n / g`, `eps_n ~ -d_a_e / g`),
//!   so the autonomous run starts at rest in velocity ([`coarse_alignment_error_with_force`]).

use nalgebra::{Matrix3, Rotation3, UnitQuaternion, Vector3};

use crate::model::names::Named;
use crate::model::navigator::DeltaQuat;
use crate::model::site::{EAST, NORTH, Site};

/// How the computer's initial attitude is found.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Alignment {
    /// The table's known attitude, zero velocity and position errors.
    Reference,
    /// Coarse alignment from the averaged sensors.
    Sensors,
}

impl Named for Alignment {
    const WHAT: &'static str = "alignment";
    const NAMES: &'static [(&'static str, Self)] =
        &[("reference", Self::Reference), ("sensors", Self::Sensors)];
}

/// The attitude error left by coarse alignment, as a rotation vector (navigation axes, rad), for
/// the mean residual drift `drift_nav` (compensated gyro output minus the true rate, navigation
/// axes) over the alignment interval.
pub fn coarse_alignment_error(site: &Site, drift_nav: &Vector3<f64>) -> Vector3<f64> {
    // Estimated east in true navigation axes: normalise((u + d) x up) = (-d_e, 0, U_n + d_n)/r,
    // a turn about Up by atan2(d_e, U_n + d_n) away from the true east (0, 0, 1).
    Vector3::new(
        0.0,
        drift_nav[EAST].atan2(site.u_north() + drift_nav[NORTH]),
        0.0,
    )
}

/// [`coarse_alignment_error`] with accelerometer errors (issue 16): the mean residual
/// accelerometer error `force_nav` (compensated output minus the true specific force, navigation
/// axes, m/s^2) tilts the estimated up `normalise(g e_up + force_nav)`, and the estimated east is
/// `normalise((u + d) x up_est)`, north completing the triad. The attitude error
/// `E = C_est C_true^T` has these axes (in true navigation axes) as its rows; its rotation
/// vector is returned.
pub fn coarse_alignment_error_with_force(
    site: &Site,
    drift_nav: &Vector3<f64>,
    force_nav: &Vector3<f64>,
) -> Vector3<f64> {
    let up = (site.specific_force_nav() + force_nav).normalize();
    let east = (site.earth_rate_nav() + drift_nav).cross(&up).normalize();
    let north = up.cross(&east);
    let e = Matrix3::from_rows(&[north.transpose(), up.transpose(), east.transpose()]);
    let q = UnitQuaternion::from_rotation_matrix(&Rotation3::from_matrix_unchecked(e));
    // The small parts of q (w - 1 is second order in the angle, so its rounding is harmless).
    let (w, v) = (q.scalar(), q.imag());
    let (w, v) = if w < 0.0 { (-w, -v) } else { (w, v) };
    DeltaQuat { s: w - 1.0, v }.rotation_vector()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn heading_error_turns_the_estimated_east_onto_omega_x_up() {
        let site = crate::model::site::test_site(58.0);
        let d = Vector3::new(1e-8, 5e-8, 2e-7);
        let eps = coarse_alignment_error(&site, &d);
        // TRIAD's east, computed directly: normalise((u + d) x up), in true navigation axes.
        let up = Vector3::new(0.0, 1.0, 0.0);
        let east_est = (site.earth_rate_nav() + d).cross(&up).normalize();
        // E = C_est C_true^T maps the estimated frame's axes: its third row is east_est.
        let e = Matrix3::identity() + DeltaQuat::from_rotation_vector(&eps).matrix_minus_identity();
        let row = e.row(2).transpose();
        assert!((row - east_est).norm() < 1e-15, "{row} vs {east_est}");
        assert_eq!(
            coarse_alignment_error(&site, &Vector3::zeros()),
            Vector3::zeros()
        );
    }

    #[test]
    fn accelerometer_errors_tilt_the_levelling_so_that_it_cancels_them() {
        let site = crate::model::site::test_site(58.0);
        let d = Vector3::new(1e-8, 5e-8, 2e-7);
        // Without an accelerometer error it is the heading error of the ideal case.
        let plain = coarse_alignment_error(&site, &d);
        let with_zero = coarse_alignment_error_with_force(&site, &d, &Vector3::zeros());
        assert!((plain - with_zero).norm() < 1e-15, "{plain} {with_zero}");
        // The computed specific force of the aligned computer, E C_t (f_k + r) = E (g up + a),
        // is vertical: the tilt cancels the horizontal accelerometer error.
        let a = Vector3::new(4e-4, -1e-4, -3e-4);
        let eps = coarse_alignment_error_with_force(&site, &d, &a);
        let e = Matrix3::identity() + DeltaQuat::from_rotation_vector(&eps).matrix_minus_identity();
        let f = e * (site.specific_force_nav() + a);
        assert!(f.x.abs() < 1e-15 && f.z.abs() < 1e-15, "{f}");
        // To first order the east tilt is a_n / g and the north tilt -a_e / g (the heading
        // error of d, 3e-3 rad here, adds second-order terms).
        let g = site.gravity_m_s2;
        assert!((eps.z - a.x / g).abs() < 1e-2 * (a.x / g).abs(), "{eps}");
        assert!((eps.x + a.z / g).abs() < 1e-2 * (a.z / g).abs(), "{eps}");
    }
}
