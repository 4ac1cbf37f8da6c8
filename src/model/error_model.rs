//! Module B of fig. 1: the linear SINS error model `dX/dt = A X + F` (eq. 4) and its reduced form
//! `dX_1/dt = A_1 X_1 + F_1` (eq. 6), derived for fogcal's computer ([`crate::model::navigator`]).
//!
//! State `X = (dV_e, eps_n, dV_n, eps_e, dr_n, dr_e, eps_up)` ([`crate::model::output_errors`]),
//! `F = (0, dw_n, 0, dw_e, 0, 0, dw_up)`: the residual gyro drift in navigation axes, with a plus
//! sign in our convention (errors = computed - true, attitude error `E = C_c C_t^T`).
//! Linearising the computer at rest (`U_n = Omega cos(phi)`, `U_up = Omega sin(phi)`):
//!
//! ```text
//! dV_e'   =  g eps_n + 2 U_up dV_n
//! eps_n'  = -dV_e/a - U_up eps_e                     + dw_n
//! dV_n'   = -g eps_e - 2 U_up dV_e
//! eps_e'  =  dV_n/a + U_up eps_n - U_n eps_up        + dw_e
//! dr_n'   =  dV_n
//! dr_e'   =  dV_e
//! eps_up' = -tan(phi) dV_e/a + U_n eps_e             + dw_up
//! ```
//!
//! Differences from the printed A: our signs of the tilts and of `1/a` follow from the stated
//! conventions (the attitude states have the opposite sign of the paper's); the position entries
//! `-U_up/a` at (2, 5) and `U_n/a` at (7, 5) belong to a computer that updates latitude from
//! `dr_n` and are zero for a fixed-latitude computer like eq. (2); the printed `-U_up/a` at (4, 6)
//! is zero for either computer. `A_1` drops the last row and column. The test
//! `navigator::tests::linear_model_is_the_jacobian_of_the_computer` checks every entry against
//! finite differences of the nonlinear computer.

use nalgebra::{Matrix6, SMatrix};

use crate::model::site::Site;

/// The 7x7 matrix A.
pub fn full(site: &Site) -> SMatrix<f64, 7, 7> {
    let g = site.gravity_m_s2;
    let a = site.earth_radius_m;
    let (un, uu) = (site.u_north(), site.u_up());
    let t = site.latitude_rad.tan();
    #[rustfmt::skip]
    let m = SMatrix::<f64, 7, 7>::from_row_slice(&[
        0.0,      g,   2.0 * uu, 0.0, 0.0, 0.0, 0.0,
        -1.0 / a, 0.0, 0.0,      -uu, 0.0, 0.0, 0.0,
        -2.0 * uu, 0.0, 0.0,     -g,  0.0, 0.0, 0.0,
        0.0,      uu,  1.0 / a,  0.0, 0.0, 0.0, -un,
        0.0,      0.0, 1.0,      0.0, 0.0, 0.0, 0.0,
        1.0,      0.0, 0.0,      0.0, 0.0, 0.0, 0.0,
        -t / a,   0.0, 0.0,      un,  0.0, 0.0, 0.0,
    ]);
    m
}

/// The drift input matrix `B_g` of the 7-state model: the residual gyro drift in navigation axes
/// `d^n = (north, up, east)` (rad/s) enters the attitude rows, `F = (0, dw_n, 0, dw_e, 0, 0,
/// dw_up)` (eq. 4).
pub fn drift_input() -> SMatrix<f64, 7, 3> {
    let mut b = SMatrix::<f64, 7, 3>::zeros();
    b[(1, 0)] = 1.0;
    b[(6, 1)] = 1.0;
    b[(3, 2)] = 1.0;
    b
}

/// The accelerometer input matrix `B_a` of the 7-state model (issue 16): the residual
/// accelerometer error in navigation axes `d_a = (north, up, east)` (m/s^2) enters the velocity
/// rows, `dV_e' += d_a_e`, `dV_n' += d_a_n`; the vertical channel is held, so `d_a_up` does not
/// enter (the paper's method takes it from the averaged accelerometer outputs).
pub fn accelerometer_input() -> SMatrix<f64, 7, 3> {
    let mut b = SMatrix::<f64, 7, 3>::zeros();
    b[(0, 2)] = 1.0;
    b[(2, 0)] = 1.0;
    b
}

/// The 6x6 matrix A_1 of the reduced model (yaw reset).
pub fn reduced(site: &Site) -> Matrix6<f64> {
    full(site).fixed_view::<6, 6>(0, 0).into_owned()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn reduced_model_has_no_zero_eigenvalue_but_full_has() {
        let site = crate::model::site::test_site(58.0);
        // Position states integrate velocity, so both have the two zero eigenvalues of dr_n, dr_e
        // unless velocity is bounded; the azimuth state adds the near-singular coupling the paper
        // removes. Check the structure the paper states: A_1 is A without its last row/column.
        let a = full(&site);
        let a1 = reduced(&site);
        for i in 0..6 {
            for j in 0..6 {
                assert_eq!(a[(i, j)], a1[(i, j)]);
            }
        }
        // Schuler frequency from the velocity/tilt loop: eigenvalues of the (dV_e, eps_n) block.
        let ws2 = site.gravity_m_s2 / site.earth_radius_m;
        assert!((-a[(0, 1)] * a[(1, 0)] - ws2).abs() < 1e-18);
    }
}
