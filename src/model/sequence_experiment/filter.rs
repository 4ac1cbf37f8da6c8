//! The Kalman filter of systematic calibration: its 30 states, the discretisation of the error
//! model over one measurement interval, the zero-velocity update with closed-loop feedback of the
//! navigation states, and the composition of the residual sensor states with the estimate in use
//! (the conventions are in the parent module's doc).

use nalgebra::{DMatrix, DVector, Matrix3, SMatrix, Vector3};

use crate::model::accelerometer::AccelerometerErrors;
use crate::model::coefficients::{GyroErrors, Quantity};
use crate::model::error_model;
use crate::model::kalman::{KalmanError, KalmanFilter};
use crate::model::navigator::{DeltaQuat, NavState};
use crate::model::noise::NoiseModel;
use crate::model::site::Site;
use crate::model::spec::FilterPriors;
use crate::model::systematic::sensor_jacobian;

/// The navigation states: the 7 of eq. (4) without the two position errors (no measurement sees
/// them and no other state depends on them), plus the free vertical velocity error.
pub(super) const NAV: usize = 6;
/// The sensor states: gyro bias (3), `N_g` (9), accelerometer bias (3), `N_a` (9).
pub(super) const SENSORS: usize = 24;
/// All states.
pub(super) const STATES: usize = NAV + SENSORS;

/// Where each state sits in the filter's state vector.
pub(super) mod index {
    /// East velocity error, m/s.
    pub const V_E: usize = 0;
    /// North attitude error, rad.
    pub const EPS_N: usize = 1;
    /// North velocity error, m/s.
    pub const V_N: usize = 2;
    /// East attitude error, rad.
    pub const EPS_E: usize = 3;
    /// Up (azimuth) attitude error, rad.
    pub const EPS_UP: usize = 4;
    /// Vertical velocity error, m/s.
    pub const V_UP: usize = 5;
    /// Gyro biases x, y, z, rad/s.
    pub const GYRO_BIAS: usize = 6;
    /// `N_g` row-major: entry (i, j) at `GYRO_N + 3 i + j`.
    pub const GYRO_N: usize = 9;
    /// Accelerometer biases, m/s^2.
    pub const ACC_BIAS: usize = 18;
    /// `N_a` row-major.
    pub const ACC_N: usize = 21;
}

/// The filter's rows of the attitude error (north, up, east).
const ATTITUDE_ROWS: [usize; 3] = [index::EPS_N, index::EPS_UP, index::EPS_E];
/// The filter's rows of the velocity error (north, up, east).
const VELOCITY_ROWS: [usize; 3] = [index::V_N, index::V_UP, index::V_E];
/// The states of eq. (4) (systematic's order) that the filter keeps, in filter order (the
/// vertical velocity is not among them).
const FROM_EQ4: [(usize, usize); 5] = [(0, 0), (1, 1), (2, 2), (3, 3), (4, 6)];

/// What the sensor states' Jacobian integrates to over one measurement interval: the moments
/// `S0 = sum J h` and `M1 = sum s J h` (s the step's midpoint from the interval's start) of the
/// Jacobians `J = [C, C e_i v_j]` of `C (N v + b)` for the gyros (`v = omega`) and the
/// accelerometers (`v = f`), accumulated per IMU step. A few hundred flops per step, so the
/// 30 x 30 algebra runs only once per interval.
#[derive(Debug, Clone, Copy, Default)]
pub(super) struct Interval {
    pub steps: usize,
    s0_gyro: SMatrix<f64, 3, 12>,
    m1_gyro: SMatrix<f64, 3, 12>,
    s0_acc: SMatrix<f64, 3, 12>,
    m1_acc: SMatrix<f64, 3, 12>,
}

impl Interval {
    /// Adds one IMU step of length `h` with the mid-step attitude `c` and the mean true rate
    /// and specific force.
    #[inline(always)]
    pub fn add(&mut self, c: &Matrix3<f64>, omega: &Vector3<f64>, force: &Vector3<f64>, h: f64) {
        let s = (self.steps as f64 + 0.5) * h;
        let jg = sensor_jacobian(c, omega) * h;
        let ja = sensor_jacobian(c, force) * h;
        self.s0_gyro += jg;
        self.m1_gyro += jg * s;
        self.s0_acc += ja;
        self.m1_acc += ja * s;
        self.steps += 1;
    }
}

/// `exp(A t)` by its Taylor series: `A` couples the tilts into the velocities with `g`, the
/// rest with the Earth rate and `1/a`, so the series' terms fall fast (the Schuler loop gain
/// `g/a` is 1.5e-6 s^-2); 30 terms are exact to round-off for intervals up to tens of seconds.
fn expm(a: &SMatrix<f64, NAV, NAV>, t: f64) -> SMatrix<f64, NAV, NAV> {
    let mut sum = SMatrix::<f64, NAV, NAV>::identity();
    let mut term = sum;
    for k in 1..30 {
        term = term * a * (t / k as f64);
        sum += term;
    }
    sum
}

/// The nav block of the error model in filter order ([`error_model::full`] without the position
/// errors; the vertical velocity has no first-order coupling: its rate is `d_a^n_up`).
pub(super) fn nav_matrix(site: &Site) -> SMatrix<f64, NAV, NAV> {
    let full = error_model::full(site);
    let mut a = SMatrix::<f64, NAV, NAV>::zeros();
    for &(i, fi) in &FROM_EQ4 {
        for &(j, fj) in &FROM_EQ4 {
            a[(i, j)] = full[(fi, fj)];
        }
    }
    a
}

/// The continuous noise densities, body axes: gyro white noise (ARW, with the axes'
/// correlation), accelerometer VRW, and the random-walk rate of the gyro bias states.
#[derive(Debug, Clone, Copy)]
pub(super) struct NoiseDensities {
    /// `sigma sqrt(dt) L`, rad/sqrt(s).
    gyro: Matrix3<f64>,
    /// `diag(VRW)`, m/s/sqrt(s).
    accelerometer: Matrix3<f64>,
    /// Variance per second of each gyro bias state's random walk, (rad/s)^2/s.
    bias_walk: [f64; 3],
}

impl NoiseDensities {
    /// From the unit's white noise `sigma_rad_s` per sample at the sample interval `dt`, the
    /// gyro noise model and the accelerometers' VRW. A bias instability (Gauss-Markov of std
    /// sigma and time tau) is modelled as a random walk of the GM's driving density
    /// `2 sigma^2 / tau` (right on time scales << tau, too much beyond); a rate random walk K as
    /// itself (`K^2`); quantization not at all (its angle error is bounded, no walk).
    pub fn new(sigma_rad_s: f64, dt: f64, model: &NoiseModel, vrw: [f64; 3]) -> Self {
        let l = model.white_cholesky.unwrap_or_else(Matrix3::identity);
        let mut bias_walk = [0.0; 3];
        for (i, w) in bias_walk.iter_mut().enumerate() {
            if let Some(gm) = &model.bias_instability {
                *w += 2.0 * gm.sigma_rad_s[i].powi(2) / gm.tau_s[i];
            }
            if let Some(k) = &model.rate_random_walk {
                *w += k[i] * k[i];
            }
        }
        Self {
            gyro: l * (sigma_rad_s * dt.sqrt()),
            accelerometer: Matrix3::from_diagonal(&Vector3::from(vrw)),
            bias_walk,
        }
    }
}

/// The filter and the fixed parts of its model.
#[derive(Debug, Clone)]
pub(super) struct SensorFilter {
    kf: KalmanFilter,
    a: SMatrix<f64, NAV, NAV>,
    noise: NoiseDensities,
    zupt_m_s: f64,
    /// `exp(A T)` and `exp(A (T - s_j))` at the midpoint `s_j` of every step of an interval,
    /// cached by the interval's step count (every interval but perhaps the last has the same).
    cached: Option<(usize, SMatrix<f64, NAV, NAV>, Vec<SMatrix<f64, NAV, NAV>>)>,
    dt: f64,
}

impl SensorFilter {
    /// A filter with zero residual states and the priors' covariance.
    pub fn new(site: &Site, noise: NoiseDensities, priors: &FilterPriors, dt: f64) -> Self {
        let mut std = [0.0; STATES];
        for (i, s) in std.iter_mut().enumerate() {
            *s = match i {
                index::EPS_N | index::EPS_E | index::EPS_UP => priors.attitude_rad,
                index::V_E | index::V_N | index::V_UP => priors.velocity_m_s,
                i if i < index::GYRO_N => priors.gyro_bias_rad_s,
                i if i < index::ACC_BIAS => priors.gyro_n,
                i if i < index::ACC_N => priors.accelerometer_bias_m_s2,
                _ => priors.accelerometer_n,
            };
        }
        let p0 = DMatrix::from_diagonal(&DVector::from_iterator(STATES, std.iter().map(|s| s * s)));
        Self {
            kf: KalmanFilter::new(DVector::zeros(STATES), &p0).expect("a diagonal positive P0"),
            a: nav_matrix(site),
            noise,
            zupt_m_s: priors.zupt_m_s,
            cached: None,
            dt,
        }
    }

    fn exponentials(&mut self, steps: usize) {
        if self.cached.as_ref().is_some_and(|(n, _, _)| *n == steps) {
            return;
        }
        let t = steps as f64 * self.dt;
        let to_end = (0..steps)
            .map(|j| expm(&self.a, t - (j as f64 + 0.5) * self.dt))
            .collect();
        self.cached = Some((steps, expm(&self.a, t), to_end));
    }

    /// The transition over the interval `iv`: `[[exp(A T), Gamma], [0, I]]` with
    /// `Gamma = int_0^T exp(A (T - s)) B(s) ds = B0 + A B1 + A^2 B2 / 2`, `B0` and `B1` from the
    /// accumulated moments and `B2 = B0 T^2 / 3` (exact for a constant `B`; `A^2 T^2/2` is
    /// 1e-4 at T = 1 s, so its error is far below that of the others).
    pub fn transition(&mut self, iv: &Interval) -> DMatrix<f64> {
        self.exponentials(iv.steps);
        let phi_nav = self.cached.as_ref().expect("just computed").1;
        let t = iv.steps as f64 * self.dt;
        let mut b0 = SMatrix::<f64, NAV, SENSORS>::zeros();
        let mut b1 = SMatrix::<f64, NAV, SENSORS>::zeros();
        for r in 0..3 {
            for c in 0..12 {
                b0[(ATTITUDE_ROWS[r], c)] = iv.s0_gyro[(r, c)];
                b1[(ATTITUDE_ROWS[r], c)] = t * iv.s0_gyro[(r, c)] - iv.m1_gyro[(r, c)];
                b0[(VELOCITY_ROWS[r], 12 + c)] = iv.s0_acc[(r, c)];
                b1[(VELOCITY_ROWS[r], 12 + c)] = t * iv.s0_acc[(r, c)] - iv.m1_acc[(r, c)];
            }
        }
        let a = &self.a;
        let gamma = b0 + a * b1 + a * a * b0 * (t * t / 6.0);
        let mut phi = DMatrix::identity(STATES, STATES);
        phi.view_mut((0, 0), (NAV, NAV)).copy_from(&phi_nav);
        phi.view_mut((0, NAV), (NAV, SENSORS)).copy_from(&gamma);
        phi
    }

    /// The factor `G` of the process noise over an interval of `steps` IMU steps with the
    /// body-to-navigation attitude `c` (at the interval's middle). The simulated noise is a
    /// constant rate (specific force) over each IMU step, whose effect at the interval's end is
    /// that of an impulse at the step's midpoint `s_j`, so the exact discrete covariance is the
    /// sum over the steps `Q = sum_j exp(A (T - s_j)) G_c G_c^T dt exp(A (T - s_j))^T` (the
    /// midpoint rule of the continuous integral, exact for the simulated record). `G` is its
    /// symmetric square root (6 columns), plus the bias random walk on the gyro bias states.
    pub fn process_noise(&mut self, steps: usize, c: &Matrix3<f64>) -> DMatrix<f64> {
        self.exponentials(steps);
        let to_end = &self.cached.as_ref().expect("just computed").2;
        let t = steps as f64 * self.dt;
        let mut gc = SMatrix::<f64, NAV, 6>::zeros();
        let gyro = c * self.noise.gyro;
        let acc = c * self.noise.accelerometer;
        for r in 0..3 {
            for k in 0..3 {
                gc[(ATTITUDE_ROWS[r], k)] = gyro[(r, k)];
                gc[(VELOCITY_ROWS[r], 3 + k)] = acc[(r, k)];
            }
        }
        let qc = gc * gc.transpose() * self.dt;
        let mut q = SMatrix::<f64, NAV, NAV>::zeros();
        for e in to_end {
            q += e * qc * e.transpose();
        }
        let eig = nalgebra::SymmetricEigen::new((q + q.transpose()) * 0.5);
        let root = eig.eigenvectors
            * SMatrix::<f64, NAV, NAV>::from_diagonal(&eig.eigenvalues.map(|l| l.max(0.0).sqrt()));
        let mut g = DMatrix::zeros(STATES, NAV + 3);
        g.view_mut((0, 0), (NAV, NAV)).copy_from(&root);
        for i in 0..3 {
            g[(index::GYRO_BIAS + i, NAV + i)] = (self.noise.bias_walk[i] * t).sqrt();
        }
        g
    }

    /// One measurement interval: the time update over `iv` (attitude `c_mid` at its middle),
    /// then the zero-velocity update with the computer's velocity errors, then the closed-loop
    /// feedback of the estimated attitude and velocity errors into the computer (`nav`, `v_up`),
    /// after which the filter's navigation states are zero again.
    pub fn interval(
        &mut self,
        iv: &Interval,
        c_mid: &Matrix3<f64>,
        nav: &mut NavState,
        v_up: &mut f64,
    ) -> Result<(), KalmanError> {
        let phi = self.transition(iv);
        let g = self.process_noise(iv.steps, c_mid);
        self.kf.predict(&phi, &g)?;
        let z = DVector::from_column_slice(&[nav.v_e, nav.v_n, *v_up]);
        let mut h = DMatrix::zeros(3, STATES);
        for (r, &i) in [index::V_E, index::V_N, index::V_UP].iter().enumerate() {
            h[(r, i)] = 1.0;
        }
        let r = DMatrix::identity(3, 3) * (self.zupt_m_s * self.zupt_m_s);
        self.kf.update(&z, &h, &r)?;
        let x = self.kf.state();
        // E = C_c C_t^T ~ I + [eps x]: turning the computed attitude by -eps^ leaves eps - eps^.
        let eps = Vector3::new(x[index::EPS_N], x[index::EPS_UP], x[index::EPS_E]);
        nav.attitude = DeltaQuat::from_rotation_vector(&(-eps)).mul(&nav.attitude);
        nav.v_e -= x[index::V_E];
        nav.v_n -= x[index::V_N];
        *v_up -= x[index::V_UP];
        for i in 0..NAV {
            self.kf.set_state(i, 0.0);
        }
        Ok(())
    }

    /// The residual sensor states and their covariance.
    pub fn sensors(&self) -> (DVector<f64>, DMatrix<f64>) {
        let x = self.kf.state().rows(NAV, SENSORS).into_owned();
        let p = self
            .kf
            .covariance()
            .view((NAV, NAV), (SENSORS, SENSORS))
            .into_owned();
        (x, p)
    }
}

/// The residual sensor states `(b_r, N_r)` of the filter composed with the estimate in use
/// `(b^, N^)` into the total coefficients, exactly: the compensated output is
/// `(I + N^)^-1 (omega_out - b^) = omega + N_r omega + b_r`, so
/// `I + N = (I + N^)(I + N_r)` and `b = b^ + (I + N^) b_r`, i.e. `N = N^ + (I + N^) N_r`.
/// Returns the 12 totals in state order (`b`, `N` row-major) and the Jacobian of that map.
fn compose(
    n_used: &Matrix3<f64>,
    b_used: &Vector3<f64>,
    residual: &[f64],
) -> ([f64; 12], SMatrix<f64, 12, 12>) {
    let m = Matrix3::identity() + n_used;
    let b_r = Vector3::new(residual[0], residual[1], residual[2]);
    let n_r = Matrix3::from_fn(|i, j| residual[3 + 3 * i + j]);
    let b = b_used + m * b_r;
    let n = n_used + m * n_r;
    let mut out = [0.0; 12];
    out[..3].copy_from_slice(b.as_slice());
    for i in 0..3 {
        for j in 0..3 {
            out[3 + 3 * i + j] = n[(i, j)];
        }
    }
    let mut jac = SMatrix::<f64, 12, 12>::zeros();
    jac.fixed_view_mut::<3, 3>(0, 0).copy_from(&m);
    for i in 0..3 {
        for k in 0..3 {
            for j in 0..3 {
                jac[(3 + 3 * i + j, 3 + 3 * k + j)] = m[(i, k)];
            }
        }
    }
    (out, jac)
}

/// The gyro coefficients of 12 totals in state order.
pub(super) fn gyro_of(totals: &[f64]) -> GyroErrors {
    GyroErrors::from_matrix(
        &Matrix3::from_fn(|i, j| totals[3 + 3 * i + j]),
        &Vector3::new(totals[0], totals[1], totals[2]),
    )
}

/// The accelerometer coefficients of 12 totals in state order.
pub(super) fn accelerometer_of(totals: &[f64]) -> AccelerometerErrors {
    AccelerometerErrors::from_matrix(
        &Matrix3::from_fn(|i, j| totals[3 + 3 * i + j]),
        &Vector3::new(totals[0], totals[1], totals[2]),
    )
}

/// The total coefficients of the filter's residual states on top of the estimates in use, and
/// the covariance of the 24 totals (state order: `b_g`, `N_g`, `b_a`, `N_a`).
pub(super) fn totals(
    x: &DVector<f64>,
    p: &DMatrix<f64>,
    gyro_used: &GyroErrors,
    acc_used: &AccelerometerErrors,
) -> (GyroErrors, AccelerometerErrors, DMatrix<f64>) {
    let (g, jg) = compose(
        &gyro_used.n_matrix(),
        &gyro_used.bias(),
        &x.as_slice()[..12],
    );
    let (a, ja) = compose(&acc_used.n_matrix(), &acc_used.bias(), &x.as_slice()[12..]);
    let mut j = DMatrix::zeros(SENSORS, SENSORS);
    j.view_mut((0, 0), (12, 12)).copy_from(&jg);
    j.view_mut((12, 12), (12, 12)).copy_from(&ja);
    let cov = &j * p * j.transpose();
    (
        gyro_of(&g),
        accelerometer_of(&a),
        (&cov + cov.transpose()) * 0.5,
    )
}

/// The coefficients of `q` as a linear functional of the 24 totals (state order), read off
/// fogcal's own definitions ([`GyroErrors::value`], [`AccelerometerErrors::value`]) on unit
/// vectors, so the signs and differences (`D_xy = v_xy - v_yx`, ...) are those of every table.
pub(super) fn functional(q: Quantity) -> [f64; SENSORS] {
    let mut c = [0.0; SENSORS];
    let gyro = Quantity::GYRO.contains(&q);
    for (k, ck) in c.iter_mut().enumerate() {
        let mut e = [0.0; 12];
        if gyro && k < 12 {
            e[k] = 1.0;
            *ck = gyro_of(&e).value(q);
        } else if !gyro && k >= 12 {
            e[k - 12] = 1.0;
            *ck = accelerometer_of(&e).value(q);
        }
    }
    c
}

/// The std of every quantity of [`Quantity::GYRO`] then [`Quantity::ACCELEROMETER`] from the
/// covariance of the totals.
pub(super) fn quantity_std(cov: &DMatrix<f64>) -> Vec<(Quantity, f64)> {
    Quantity::GYRO
        .iter()
        .chain(&Quantity::ACCELEROMETER)
        .map(|&q| {
            let c = DVector::from_column_slice(&functional(q));
            (q, (c.transpose() * cov * &c)[0].max(0.0).sqrt())
        })
        .collect()
}

/// The row of `E - I` that gives the vertical component, from the attitude error quaternion:
/// row 1 (up) of `2 w [v x] + 2 [v x]^2`.
#[inline(always)]
pub(super) fn up_row_minus_identity(q: &DeltaQuat) -> Vector3<f64> {
    let (v, w) = (q.v, 1.0 + q.s);
    let n2 = v.norm_squared();
    Vector3::new(
        2.0 * (w * v.z + v.x * v.y),
        2.0 * (v.y * v.y - n2),
        2.0 * (v.y * v.z - w * v.x),
    )
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::coefficients::Misalignment;

    #[test]
    fn composition_is_exact() {
        // Residual states of a compensated triad, from two known totals: composing them back
        // with the estimate in use gives the truth to round-off.
        let truth = GyroErrors {
            scale_factor: [0.023, -0.011, 0.017],
            bias_rad_s: [1e-6, -2e-6, 3e-6],
            misalignment_rad: Misalignment {
                xy: 1e-3,
                yx: -2e-3,
                zx: 5e-4,
                xz: -7e-4,
                yz: 3e-4,
                zy: 9e-4,
            },
        };
        let used = GyroErrors {
            scale_factor: [0.02, -0.01, 0.015],
            bias_rad_s: [0.5e-6, -1e-6, 2e-6],
            misalignment_rad: Misalignment {
                xy: 8e-4,
                ..Default::default()
            },
        };
        let m = Matrix3::identity() + used.n_matrix();
        let mi = m.try_inverse().unwrap();
        let n_r = mi * (Matrix3::identity() + truth.n_matrix()) - Matrix3::identity();
        let b_r = mi * (truth.bias() - used.bias());
        let mut x = [0.0; 12];
        x[..3].copy_from_slice(b_r.as_slice());
        for i in 0..3 {
            for j in 0..3 {
                x[3 + 3 * i + j] = n_r[(i, j)];
            }
        }
        let (tot, _) = compose(&used.n_matrix(), &used.bias(), &x);
        let back = gyro_of(&tot);
        for q in Quantity::GYRO {
            let (a, b) = (back.value(q), truth.value(q));
            assert!(
                (a - b).abs() < 1e-16 + 1e-13 * b.abs(),
                "{q}: {a:e} vs {b:e}"
            );
        }
    }

    #[test]
    fn functionals_follow_the_tables_signs() {
        // v_xz = -N[0][2], D_xy = N01 + N10, acc_v_zy = -N_a[2][1].
        let c = functional(Quantity::VXz);
        assert_eq!(c[3 + 2], -1.0);
        assert_eq!(c.iter().map(|x| x.abs()).sum::<f64>(), 1.0);
        let c = functional(Quantity::DXy);
        assert_eq!((c[3 + 1], c[3 + 3]), (1.0, 1.0));
        let c = functional(Quantity::AccVZy);
        assert_eq!(c[12 + 3 + 7], -1.0);
        let c = functional(Quantity::WnY);
        assert_eq!(c[1], 1.0);
    }
}
