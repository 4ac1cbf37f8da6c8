//! Module Sigma/A of fig. 1: the output-error vector `X(t)` from the computed versus the true state.
//!
//! `X = (dV_e, eps_n, dV_n, eps_e, dr_n, dr_e, eps_up)`, the paper's
//! `(dV_e, dgamma, dV_n, dtheta, dr_n, dr_e, dpsi)` in our signs: `eps` is the rotation vector of the
//! attitude error `E = C_computed C_true^T` in navigation axes (not differences of Euler angles),
//! so `eps_n` and `eps_e` are the tilts about north and east and `eps_up` the azimuth error;
//! velocities in m/s, positions in m, every error = computed - true. The reduced model of eq. (6)
//! uses the first six.

use crate::model::lanes::Lanes;
use crate::model::navigator::NavState;

/// Number of states of the full error model.
pub const FULL: usize = 7;
/// Number of states of the reduced error model (yaw reset).
pub const REDUCED: usize = 6;

/// `X(t)` of the full 7-state model.
#[inline(always)]
pub fn output_errors(x: &NavState) -> [f64; FULL] {
    let eps = x.attitude.rotation_vector();
    from_parts([eps.x, eps.y, eps.z], x.v_n, x.v_e, x.r_n, x.r_e)
}

/// `X_1(t)` of the reduced 6-state model.
#[inline(always)]
pub fn reduced_output_errors(x: &NavState) -> [f64; REDUCED] {
    let eps = x.attitude.rotation_vector();
    from_parts([eps.x, eps.y, eps.z], x.v_n, x.v_e, x.r_n, x.r_e)
}

/// The first `C` states of `X` (`C` = [`REDUCED`] or [`FULL`]) from the attitude error's
/// rotation vector `eps` (north, up, east), the velocities and the positions, in any lanes.
#[inline(always)]
pub fn from_parts<T: Lanes, const C: usize>(eps: [T; 3], v_n: T, v_e: T, r_n: T, r_e: T) -> [T; C] {
    const { assert!(C == REDUCED || C == FULL) };
    let full = [v_e, eps[0], v_n, eps[2], r_n, r_e, eps[1]];
    *full.first_chunk().expect("C <= FULL")
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::Vector3;

    #[test]
    fn state_layout() {
        let x = NavState {
            attitude: crate::model::navigator::DeltaQuat::from_rotation_vector(&Vector3::new(
                1e-5, 2e-5, 3e-5,
            )),
            v_n: 1.0,
            v_e: 2.0,
            r_n: 3.0,
            r_e: 4.0,
        };
        let full = output_errors(&x);
        assert_eq!(full[0], 2.0);
        assert_eq!(full[2], 1.0);
        assert_eq!([full[4], full[5]], [3.0, 4.0]);
        assert!((full[1] - 1e-5).abs() < 1e-18 && (full[3] - 3e-5).abs() < 1e-18);
        assert!((full[6] - 2e-5).abs() < 1e-18);
        assert_eq!(&full[..6], &reduced_output_errors(&x));
    }
}
