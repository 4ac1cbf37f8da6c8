//! The error model of systematic calibration (issue 17): the computer's 7 error states of
//! [`crate::model::error_model`] augmented by the residual sensor errors, with the table's motion
//! entering through the true attitude, rate and specific force at each instant.
//!
//! # State
//! `x = (X, b_g, N_g, b_a, N_a)`, 31 components ([`index`]):
//! * `X = (dV_e, eps_n, dV_n, eps_e, dr_n, dr_e, eps_up)`, the 7 states of eq. (4) in fogcal's
//!   signs (errors = computed - true; attitude error `E = C_c C_t^T`, navigation axes north, up,
//!   east);
//! * `b_g` (rad/s) and `N_g` (row-major, dimensionless) the residual gyro errors in body axes,
//!   the gyro output error being `N_g omega + b_g` (eq. 1, with `N_g` holding the scale factors
//!   on its diagonal and the misalignments of eq. 1 off it; [`crate::model::coefficients`]);
//! * `b_a` (m/s^2) and `N_a` (row-major) the residual accelerometer errors, output error
//!   `N_a f + b_a` ([`crate::model::accelerometer`]).
//!
//! All nine entries of each `N` are states; which of them a filter estimates (the paper's 6 + 3,
//! or a lower-triangular accelerometer matrix) is the filter's choice of rows, not this model's.
//!
//! # Dynamics
//! `dx/dt = F(t) x`, with `F = [[A, B_g(t), B_a(t)], [0, 0, 0]]`: `A` is the matrix of eq. (4)
//! for a computer at rest ([`crate::model::error_model::full`]); it does not depend on the
//! table's attitude, because the computer's error equations in navigation axes see the table
//! only through the residual drift `d^n = C_t (N_g omega + b_g)` and the residual specific-force
//! error `d_a^n = C_t (N_a f + b_a)` ([`crate::model::navigator`], delta form). So a turning
//! table changes `B_g(t)` and `B_a(t)` only:
//! * `d^n` enters the tilt and azimuth rows, `eps_n' += d^n_n`, `eps_e' += d^n_e`,
//!   `eps_up' += d^n_up`; `d(C N omega)/dN_ij = C e_i omega_j`;
//! * `d_a^n` enters the horizontal velocity rows, `dV_n' += d_a_n`, `dV_e' += d_a_e` (the
//!   vertical channel is held).
//!
//! The sensor errors are constants (their noise is the filter's process noise).

use nalgebra::{DMatrix, DVector, Matrix3, SMatrix, Vector3};

use crate::model::error_model;
use crate::model::site::Site;

/// The number of states.
pub const STATES: usize = 31;

/// Where each block of the state starts.
pub mod index {
    /// The 7 computer error states of eq. (4).
    pub const NAV: usize = 0;
    /// The gyro biases (x, y, z), rad/s.
    pub const GYRO_BIAS: usize = 7;
    /// The gyro matrix `N_g`, row-major: entry (i, j) at `GYRO_N + 3 i + j`.
    pub const GYRO_N: usize = 10;
    /// The accelerometer biases (x, y, z), m/s^2.
    pub const ACC_BIAS: usize = 19;
    /// The accelerometer matrix `N_a`, row-major.
    pub const ACC_N: usize = 22;
}

/// The true motion at one instant: body-to-navigation attitude, angular rate and specific force
/// in body axes.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Motion {
    /// `C_b^n`.
    pub c_b_n: Matrix3<f64>,
    /// `omega_ib^b`, rad/s.
    pub omega_b: Vector3<f64>,
    /// `f^b`, m/s^2.
    pub f_b: Vector3<f64>,
}

/// The residual sensor errors of a state vector, navigation axes: `(d^n, d_a^n)`.
pub fn sensor_errors_nav(x: &DVector<f64>, m: &Motion) -> (Vector3<f64>, Vector3<f64>) {
    let block = |at: usize| Matrix3::from_fn(|i, j| x[at + 3 * i + j]);
    let vector = |at: usize| Vector3::new(x[at], x[at + 1], x[at + 2]);
    let drift = block(index::GYRO_N) * m.omega_b + vector(index::GYRO_BIAS);
    let force = block(index::ACC_N) * m.f_b + vector(index::ACC_BIAS);
    (m.c_b_n * drift, m.c_b_n * force)
}

/// The Jacobian of `C (N v + b)` in `(b, N)` (`N` row-major): `C`, then `C e_i v_j`.
pub(crate) fn sensor_jacobian(c: &Matrix3<f64>, v: &Vector3<f64>) -> SMatrix<f64, 3, 12> {
    let mut j = SMatrix::<f64, 3, 12>::zeros();
    j.fixed_view_mut::<3, 3>(0, 0).copy_from(c);
    for i in 0..3 {
        for k in 0..3 {
            j.column_mut(3 + 3 * i + k).copy_from(&(c.column(i) * v[k]));
        }
    }
    j
}

/// The system matrix `F(t)` at the motion `m` (module doc): `A`, and the sensor columns as the
/// error model's input matrices ([`error_model::drift_input`], [`error_model::accelerometer_input`])
/// times the Jacobians of `d^n` and `d_a^n` in the sensor states.
pub fn system_matrix(site: &Site, m: &Motion) -> DMatrix<f64> {
    let mut f = DMatrix::zeros(STATES, STATES);
    f.view_mut((index::NAV, index::NAV), (7, 7))
        .copy_from(&error_model::full(site));
    f.view_mut((index::NAV, index::GYRO_BIAS), (7, 12))
        .copy_from(&(error_model::drift_input() * sensor_jacobian(&m.c_b_n, &m.omega_b)));
    f.view_mut((index::NAV, index::ACC_BIAS), (7, 12))
        .copy_from(&(error_model::accelerometer_input() * sensor_jacobian(&m.c_b_n, &m.f_b)));
    f
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::navigator::{self, NavParams, NavState};
    use crate::model::table_sequence::{TableMotion, TableSequence, TurnProfile};
    use crate::model::units::{deg_per_h_to_rad_per_s, deg_to_rad};

    fn motion_at(t: &TableMotion, time: f64, site: &Site) -> Motion {
        Motion {
            c_b_n: t.attitude(time),
            omega_b: t.angular_rate_body(time, site),
            f_b: t.specific_force_body(time, site),
        }
    }

    /// Sensor errors of navigation and tactical grade: gyro biases 0.01-0.03 deg/h, `N_g` entries
    /// 1e-5 to 5e-5; accelerometer biases 20-50 micro-g, `N_a` entries 2e-5 to 6e-5.
    fn sensor_state() -> DVector<f64> {
        let mut x = DVector::zeros(STATES);
        for i in 0..3 {
            x[index::GYRO_BIAS + i] = deg_per_h_to_rad_per_s(0.01 * (i as f64 + 1.0));
            x[index::ACC_BIAS + i] = 9.8e-6 * (20.0 + 15.0 * i as f64);
            for j in 0..3 {
                let k = (3 * i + j) as f64;
                x[index::GYRO_N + 3 * i + j] =
                    1e-5 * (1.0 + 0.5 * k) * if (i + j) % 2 == 0 { 1.0 } else { -1.0 };
                x[index::ACC_N + 3 * i + j] = 2e-5 + 0.5e-5 * k;
            }
        }
        x
    }

    #[test]
    fn the_linear_model_follows_the_computer_through_the_turns() {
        // The nonlinear computer (delta form) driven along the first part of the 19-position
        // sequence with constant sensor errors, against the linear model dx/dt = F(t) x
        // integrated with the same per-step motion: the difference is second order in the
        // errors (attitude errors ~6e-5 rad: relative 2e-6 to 1.2e-4 seen; without the table rate in F the
        // first state is off by 94 %).
        let site = crate::model::site::test_site(34.0);
        let seq = TableSequence::nineteen_position(
            TableSequence::nineteen_position_start(),
            deg_to_rad(9.0),
            20.0,
            TurnProfile::Smooth,
        );
        let table = TableMotion::new(&seq).unwrap();
        let h = 0.05;
        let p = NavParams::new(&site, h, false);
        let mut nav = NavState::at_rest(Vector3::zeros());
        let mut x = sensor_state();
        let steps = (150.0 / h) as usize; // dwell, two turns, their dwells
        for k in 0..steps {
            let m = motion_at(&table, (k as f64 + 0.5) * h, &site);
            let (dn, da) = sensor_errors_nav(&x, &m);
            navigator::step_with_force(&p, &mut nav, &dn, &da);
            // RK4 with F held at the mid-step motion, as the computer holds dn and da.
            let f = system_matrix(&site, &m);
            let k1 = &f * &x;
            let k2 = &f * (&x + &k1 * (h / 2.0));
            let k3 = &f * (&x + &k2 * (h / 2.0));
            let k4 = &f * (&x + &k3 * h);
            x += (k1 + k2 * 2.0 + k3 * 2.0 + k4) * (h / 6.0);
        }
        let eps = nav.attitude.rotation_vector();
        let computer = [nav.v_e, eps.x, nav.v_n, eps.z, nav.r_n, nav.r_e, eps.y];
        for (i, name) in ["dV_e", "eps_n", "dV_n", "eps_e", "dr_n", "dr_e", "eps_up"]
            .iter()
            .enumerate()
        {
            let (lin, nonlin) = (x[i], computer[i]);
            assert!(nonlin.abs() > 0.0, "{name} stays zero");
            let rel = ((lin - nonlin) / nonlin).abs();
            assert!(
                rel < 1e-3,
                "{name}: linear {lin:e}, computer {nonlin:e}, rel {rel:e}"
            );
        }
    }

    #[test]
    fn each_sensor_state_enters_as_its_derivative() {
        // F's sensor columns are the derivatives of (d^n, d_a^n) placed into their rows:
        // central differences of sensor_errors_nav for every sensor state, at a tilted attitude.
        let site = crate::model::site::test_site(50.0);
        let r = nalgebra::Rotation3::from_euler_angles(0.3, -0.7, 1.1).into_inner();
        let m = Motion {
            c_b_n: r,
            omega_b: r.transpose() * site.earth_rate_nav() + Vector3::new(0.1, -0.05, 0.2),
            f_b: r.transpose() * Vector3::new(0.0, site.gravity_m_s2, 0.0),
        };
        let f = system_matrix(&site, &m);
        for j in index::GYRO_BIAS..STATES {
            let mut e = DVector::zeros(STATES);
            e[j] = 1.0;
            let (dn, da) = sensor_errors_nav(&e, &m);
            // d^n (north, up, east) into eps_n, eps_up, eps_e; d_a north and east into dV_n, dV_e.
            let mut column = DVector::<f64>::zeros(7);
            for (nav, row) in [1, 6, 3].into_iter().enumerate() {
                column[row] += dn[nav];
            }
            column[2] += da[0];
            column[0] += da[2];
            for i in 0..7 {
                assert!((f[(i, j)] - column[i]).abs() < 1e-15, "F[{i},{j}]");
            }
            for i in 7..STATES {
                assert_eq!(f[(i, j)], 0.0);
            }
        }
        // And the up component of the specific-force error enters no row.
        let mut e = DVector::zeros(STATES);
        e[index::ACC_BIAS] = 1.0;
        let (_, da) = sensor_errors_nav(&e, &m);
        assert!(da[1].abs() > 0.1, "this attitude puts part of acc x on up");
        let column_sum: f64 = (0..7).map(|i| f[(i, index::ACC_BIAS)].abs()).sum();
        assert!((column_sum - da[0].abs() - da[2].abs()).abs() < 1e-15);
    }
}
