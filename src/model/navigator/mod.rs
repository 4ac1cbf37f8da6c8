//! The onboard computer (module BV of fig. 1, eq. 2) for a stationary base, nonlinear.
//!
//! # Conventions
//! Navigation axes north, up, east ([`crate::model::site`]). The computer integrates the attitude matrix
//! `C_b^n` by the Poisson equation `dC/dt = C [omega_b x] - [omega_in x] C` with
//! `omega_in = u + omega_en`, the Earth rate plus the transport rate
//! `omega_en = (V_e/a, V_e tan(phi)/a, -V_n/a)` computed from its own velocity, and the horizontal
//! velocity by `dV/dt = C f^b + g^n - (2u + omega_en) x V` (Coriolis and transport terms); the
//! vertical channel is held at zero (the base is known to be still) and latitude is fixed, as in
//! eq. (2). Positions are the integrals of the horizontal velocities. The true velocity and
//! position are zero, so the computed ones *are* the errors.
//!
//! # Delta form
//! The attitude is carried as the attitude error `E = C_computed C_true^T` (navigation axes), as a
//! unit quaternion stored by its small parts, `q_E = (1 + s, v)` ([`DeltaQuat`]), instead of
//! `C_computed` itself. With a constant rate over a step the exact update is
//! `C' = exp(-h[omega_in x]) C exp(h[omega_b x])`, which in delta form reads
//! `q_E' = q(-h (u + omega_en)) q_E q(h (u + d^n))`, where `d^n = C_true (omega_c - omega_k)` is the
//! compensated gyro output minus the true rate, in navigation axes, and `q(theta)` the quaternion
//! of the rotation vector `theta`. Products are taken on the small parts, so round-off is
//! relative to the errors, not to 1: the same computation as integrating `C_b^n`, with a round-off
//! floor orders of magnitude lower, and half the arithmetic of rotation matrices.
//! The specific-force term `C f^b + g^n = (E - I) f^n` uses the mean of `E` before and after the
//! step.
//!
//! # Accelerometers with errors
//! With accelerometer errors (issue 16) the computer integrates the compensated, measured
//! specific force: `C_c f_c + g^n = (E - I) f^n + E d_a^n`, with `d_a^n = C_true (f_c - f_k)` the
//! residual accelerometer error in navigation axes; the velocity equation gains the horizontal
//! components of `E d_a^n`, with `E` averaged over the step like the gravity term
//! ([`step_with_force`], [`NavLanes::step_with_force`], [`error_rates_with_force`]). Ideal
//! accelerometers take the path without that term, with the arithmetic of before.
//!
//! # Yaw reset
//! With `yaw_reset` (the reduced model of eq. 6, default) the computed attitude is turned about Up
//! after every step by the angle that zeroes the Up component of the attitude-error rotation
//! vector (`q_E <- q_up(alpha) q_E` with `tan(alpha/2) = -v_up / (1 + s)`), so `dpsi = 0` and the
//! error model loses its azimuth state.
//!
//! # Compensation
//! The computer corrects the gyro outputs with an estimate `(N^, C^)` of the coefficients by the
//! exact inverse of eq. (1): `omega_c = (I + N^)^-1 (omega - C^)` ([`Compensation`]).

pub(crate) mod lanes;

use nalgebra::{Matrix3, Vector3};

use crate::model::coefficients::GyroErrors;
use crate::model::lanes::{Lanes, MAX_LANES};
use crate::model::site::Site;

/// The constant parameters of the computer.
#[derive(Debug, Clone, Copy)]
pub struct NavParams {
    /// Earth rate in navigation axes, rad/s.
    pub u: Vector3<f64>,
    /// g, m/s^2.
    pub gravity: f64,
    /// Earth radius, m.
    pub radius: f64,
    /// 1 / radius, 1/m.
    inv_radius: f64,
    /// tan(latitude).
    pub tan_lat: f64,
    /// Integration step = gyro sample interval, s.
    pub dt: f64,
    /// Reset yaw to the table about Up after every step.
    pub yaw_reset: bool,
    one: lanes::Constants<f64>,
}

impl NavParams {
    /// The parameters of the computer at `site`, stepping every `dt` s, with or without the
    /// yaw reset.
    pub fn new(site: &Site, dt: f64, yaw_reset: bool) -> Self {
        let mut p = Self {
            u: site.earth_rate_nav(),
            gravity: site.gravity_m_s2,
            radius: site.earth_radius_m,
            inv_radius: 1.0 / site.earth_radius_m,
            tan_lat: site.latitude_rad.tan(),
            dt,
            yaw_reset,
            one: lanes::Constants::placeholder(),
        };
        p.one = lanes::Constants::new(&p);
        p
    }

    /// The transport rate `omega_en` for horizontal velocities (north, east), rad/s.
    #[inline(always)]
    fn transport_rate(&self, v_n: f64, v_e: f64) -> Vector3<f64> {
        let k = self.inv_radius;
        Vector3::new(v_e * k, v_e * self.tan_lat * k, -v_n * k)
    }
}

/// A unit quaternion `q = (1 + s, v)` stored by its small parts (Hamilton's convention,
/// `R(q) x = q x q*`, `R(p q) = R(p) R(q)`); the identity is `s = 0, v = 0`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DeltaQuat {
    /// Scalar part minus one.
    pub s: f64,
    /// Vector part.
    pub v: Vector3<f64>,
}

impl DeltaQuat {
    /// The rotation by the rotation vector `theta` (rad).
    #[inline(always)]
    pub fn from_rotation_vector(theta: &Vector3<f64>) -> Self {
        Self::from_lanes(&turn([theta.x, theta.y, theta.z]))
    }

    fn from_lanes(q: &lanes::Quat<f64>) -> Self {
        Self {
            s: q.s,
            v: Vector3::from(q.v),
        }
    }

    fn to_lanes(self) -> lanes::Quat<f64> {
        lanes::Quat {
            s: self.s,
            v: [self.v.x, self.v.y, self.v.z],
        }
    }

    /// The product `self * other` (apply `other` first), computed on the small parts.
    #[inline(always)]
    pub fn mul(&self, o: &Self) -> Self {
        Self::from_lanes(&lanes::quat_mul(&self.to_lanes(), &o.to_lanes()))
    }

    /// The rotation vector (rad) of the rotation.
    #[inline(always)]
    pub fn rotation_vector(&self) -> Vector3<f64> {
        if let Some(eps) = lanes::rotation_vector_series(&self.to_lanes()) {
            return Vector3::from(eps);
        }
        let n2 = self.v.norm_squared();
        // 2 atan2(|v|, w) / |v| = (2/w) atan(x)/x with x = |v|/w; for small rotations
        // (|v| < 1e-3, so |s| < 1e-6) both series are exact to double precision.
        let factor = if n2 < 1e-6 {
            let inv_w = inv_one_plus(self.s);
            let r2 = n2 * inv_w * inv_w;
            2.0 * inv_w * (1.0 - r2 * (1.0 / 3.0 - r2 / 5.0))
        } else {
            let n = n2.sqrt();
            2.0 * n.atan2(1.0 + self.s) / n
        };
        self.v * factor
    }

    /// `R(q) - I = 2 w [v x] + 2 [v x]^2`.
    pub fn matrix_minus_identity(&self) -> Matrix3<f64> {
        let k = self.v.cross_matrix();
        k * (2.0 * (1.0 + self.s)) + k * k * 2.0
    }

    /// The horizontal (north, east) components of `(R(q) - I) e_up`.
    #[cfg(test)]
    fn tilt_of_up(&self) -> [f64; 2] {
        lanes::tilt_of_up(&self.to_lanes())
    }

    /// Turn about Up so that the Up component of the rotation vector is zero:
    /// `q <- q_up(alpha) q` with `tan(alpha/2) = -v_up / w`.
    #[cfg(test)]
    fn reset_yaw(&mut self) {
        let mut q = self.to_lanes();
        reset_yaw(&mut q);
        *self = Self::from_lanes(&q);
    }
}

/// `q(theta)`: by its series for small angles (exact to double precision below 1e-3 rad), else by
/// `cos(t) - 1 = -2 sin^2(t/2)` and `sin(t)/t` of the half-angle `t`.
fn turn(theta: [f64; 3]) -> lanes::Quat<f64> {
    lanes::quat_from_rotation_vector(theta).unwrap_or_else(|| {
        let half = theta.map(|x| 0.5 * x);
        let t = (half[0] * half[0] + half[1] * half[1] + half[2] * half[2]).sqrt();
        let sh = (0.5 * t).sin();
        let k = t.sin() / t;
        lanes::Quat {
            s: -2.0 * sh * sh,
            v: half.map(|x| x * k),
        }
    })
}

/// The yaw reset: `q <- q_up(alpha) q` with `tan(alpha/2) = -v_up / w`, by its series where they
/// are exact (every step after the first), else exactly.
fn reset_yaw(q: &mut lanes::Quat<f64>) {
    if lanes::reset_yaw_series(q) {
        return;
    }
    let t = if q.s.abs() < lanes::RESET_SERIES_S {
        -q.v[1] * (1.0 - q.s)
    } else {
        -q.v[1] / (1.0 + q.s)
    };
    let t2 = t * t;
    let (ca, sr) = if t2 < lanes::RESET_SERIES_T2 {
        let sr = -(0.5 * t2) * (1.0 - 0.75 * t2);
        (1.0 + sr, sr)
    } else {
        let r = (1.0 + t2).sqrt();
        let ca = 1.0 / r;
        (ca, -t2 * ca / (1.0 + r)) // cos(alpha/2) - 1, without cancellation
    };
    lanes::apply_reset(q, t * ca, sr);
}

/// `1 / (1 + s)`, by its series where `|s| < 1e-4` (exact to double precision: the first
/// omitted term is `s^5`), else by division.
#[inline(always)]
fn inv_one_plus(s: f64) -> f64 {
    if s.abs() < 1e-4 {
        1.0 - s * (1.0 - s * (1.0 - s * (1.0 - s)))
    } else {
        1.0 / (1.0 + s)
    }
}

/// The computer's state, as errors with respect to the (resting) truth.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct NavState {
    /// The attitude error `E = C_computed C_true^T`.
    pub attitude: DeltaQuat,
    /// North velocity, m/s.
    pub v_n: f64,
    /// East velocity, m/s.
    pub v_e: f64,
    /// North position error, m.
    pub r_n: f64,
    /// East position error, m.
    pub r_e: f64,
}

impl NavState {
    fn to_lanes(self) -> lanes::State<f64> {
        let q = self.attitude.to_lanes();
        lanes::State {
            q,
            tilt: lanes::tilt_of_up(&q),
            v_n: self.v_n,
            v_e: self.v_e,
            r_n: self.r_n,
            r_e: self.r_e,
        }
    }

    fn from_lanes(x: &lanes::State<f64>) -> Self {
        Self {
            attitude: DeltaQuat::from_lanes(&x.q),
            v_n: x.v_n,
            v_e: x.v_e,
            r_n: x.r_n,
            r_e: x.r_e,
        }
    }

    /// At rest with the attitude error of rotation vector `eps` (navigation axes, rad; zero for
    /// reference alignment).
    pub fn at_rest(eps: Vector3<f64>) -> Self {
        Self {
            attitude: DeltaQuat::from_rotation_vector(&eps),
            v_n: 0.0,
            v_e: 0.0,
            r_n: 0.0,
            r_e: 0.0,
        }
    }
}

/// `exp([theta x]) - I`, accurate for small angles.
#[inline(always)]
pub fn rotation_minus_identity(theta: &Vector3<f64>) -> Matrix3<f64> {
    let t2 = theta.norm_squared();
    // sin(t)/t and (1 - cos t)/t^2; the series are exact to double precision below 1e-3 rad.
    let (a, b) = if t2 < 1e-6 {
        (
            1.0 - t2 / 6.0 * (1.0 - t2 / 20.0),
            0.5 - t2 / 24.0 * (1.0 - t2 / 30.0),
        )
    } else {
        let t = t2.sqrt();
        (t.sin() / t, (1.0 - t.cos()) / t2)
    };
    let (x, y, z) = (theta.x, theta.y, theta.z);
    // a [theta x] + b (theta theta^T - t2 I)
    Matrix3::new(
        b * (x * x - t2),
        b * x * y - a * z,
        b * x * z + a * y,
        b * x * y + a * z,
        b * (y * y - t2),
        b * y * z - a * x,
        b * x * z - a * y,
        b * y * z + a * x,
        b * (z * z - t2),
    )
}

/// One integration step of length `dt` with the compensated residual drift `dn` (navigation axes,
/// rad/s) held over the step.
#[inline(always)]
pub fn step(p: &NavParams, x: &mut NavState, dn: &Vector3<f64>) {
    let mut s = x.to_lanes();
    step_lanes(p, &mut s, [dn.x, dn.y, dn.z], None);
    *x = NavState::from_lanes(&s);
}

/// [`step`] with accelerometer errors: `da` is the residual accelerometer error in navigation
/// axes (compensated output minus the true specific force, m/s^2) held over the step; the
/// computer's specific force is `C_c f_c = E C_true (f_k + r)`, so its velocity equation gains
/// the horizontal components of `E da`.
#[inline(always)]
pub fn step_with_force(p: &NavParams, x: &mut NavState, dn: &Vector3<f64>, da: &Vector3<f64>) {
    let mut s = x.to_lanes();
    step_lanes(p, &mut s, [dn.x, dn.y, dn.z], Some([da.x, da.y, da.z]));
    *x = NavState::from_lanes(&s);
}

/// [`step`] on the lane representation: the series path, or the exact one where a series is out
/// of its range.
#[inline(always)]
fn step_lanes(p: &NavParams, x: &mut lanes::State<f64>, dn: [f64; 3], da: Option<[f64; 3]>) {
    let c = &p.one;
    if lanes::step_series(c, x, dn, da).is_some() {
        return;
    }
    let k = c.inv_radius;
    let w_en = [x.v_e * k, x.v_e * c.tan_lat * k, -x.v_n * k];
    let nav = turn(std::array::from_fn(|i| -(c.u[i] + w_en[i]) * c.h));
    let body = turn(std::array::from_fn(|i| (c.u[i] + dn[i]) * c.h));
    let old = x.q;
    let mut q = lanes::quat_mul(&nav, &lanes::quat_mul(&old, &body));
    if c.yaw_reset {
        reset_yaw(&mut q);
    }
    lanes::finish_step(c, x, q, w_en[1], da);
}

/// `V::N` navigators stepped together in vector lanes (`navigator/lanes.rs`): the same results
/// as [`step`] on each, bit for bit, in a fraction of the time.
#[derive(Debug, Clone, Copy)]
pub struct NavLanes<V: Lanes> {
    c: lanes::Constants<V>,
    state: lanes::State<V>,
}

impl<V: Lanes> NavLanes<V> {
    /// The navigators of lanes `0..V::N`, lane `l` in state `state(l)`.
    #[inline(always)]
    pub fn new(p: &NavParams, mut state: impl FnMut(usize) -> NavState) -> Self {
        Self {
            c: lanes::Constants::new(p),
            state: lanes::pack(|l| state(l).to_lanes()),
        }
    }

    /// One step of every lane, with its residual drift `dn` (navigation axes, rad/s; the
    /// components in lanes).
    #[inline(always)]
    pub fn step(&mut self, p: &NavParams, dn: [V; 3]) {
        if lanes::step_series(&self.c, &mut self.state, dn, None).is_none() {
            self.step_exactly(p, dn, None);
        }
    }

    /// [`Self::step`] with every lane's residual accelerometer error `da` (navigation axes,
    /// m/s^2), as [`step_with_force`].
    #[inline(always)]
    pub fn step_with_force(&mut self, p: &NavParams, dn: [V; 3], da: [V; 3]) {
        if lanes::step_series(&self.c, &mut self.state, dn, Some(da)).is_none() {
            self.step_exactly(p, dn, Some(da));
        }
    }

    /// [`Self::step`] lane by lane on the scalar path, where a lane left the series' range.
    #[cold]
    #[inline(never)]
    fn step_exactly(&mut self, p: &NavParams, dn: [V; 3], da: Option<[V; 3]>) {
        let dn = dn.map(|d| d.to_array());
        let da = da.map(|da| da.map(|d| d.to_array()));
        let mut x = [lanes::unpack(&self.state, 0); MAX_LANES];
        for (l, x) in x.iter_mut().enumerate().take(V::N) {
            *x = lanes::unpack(&self.state, l);
            let da_l = da.as_ref().map(|da| da.map(|d| d.as_ref()[l]));
            step_lanes(p, x, dn.map(|d| d.as_ref()[l]), da_l);
        }
        self.state = lanes::pack(|l| x[l]);
    }

    /// Lane `l`'s state.
    #[inline(always)]
    pub fn state(&self, l: usize) -> NavState {
        NavState::from_lanes(&lanes::unpack(&self.state, l))
    }

    /// Every lane's attitude error, as the small parts of its quaternion ([`DeltaQuat`]).
    #[inline(always)]
    pub(crate) fn attitudes(&self) -> lanes::Quat<V> {
        self.state.q
    }

    /// The horizontal velocities (north, east), m/s, and position errors (north, east), m.
    #[inline(always)]
    pub fn velocities_and_positions(&self) -> [V; 4] {
        let x = &self.state;
        [x.v_n, x.v_e, x.r_n, x.r_e]
    }

    /// The rotation vector of every lane's attitude error (navigation axes, rad), as
    /// [`DeltaQuat::rotation_vector`] gives it.
    #[inline(always)]
    pub fn rotation_vectors(&self) -> [V; 3] {
        match lanes::rotation_vector_series(&self.state.q) {
            Some(eps) => eps,
            None => self.rotation_vectors_exactly(),
        }
    }

    /// [`Self::rotation_vectors`] lane by lane on the scalar path.
    #[cold]
    #[inline(never)]
    fn rotation_vectors_exactly(&self) -> [V; 3] {
        let mut eps = [Vector3::zeros(); MAX_LANES];
        for (l, e) in eps.iter_mut().enumerate().take(V::N) {
            *e = self.state(l).attitude.rotation_vector();
        }
        std::array::from_fn(|i| V::from_fn(|l| eps[l][i]))
    }
}

/// The continuous-time error dynamics of the computer without yaw reset, in the state of the
/// 7-state model `X = (dV_e, eps_n, dV_n, eps_e, dr_n, dr_e, eps_up)` ([`crate::model::output_errors`]),
/// for a constant residual drift `dn` in navigation axes. [`step`] discretises exactly these
/// equations; the tests check that [`crate::model::error_model`] is their Jacobian at rest.
pub fn error_rates(p: &NavParams, x: &[f64; 7], dn: &Vector3<f64>) -> [f64; 7] {
    error_rates_with_force(p, x, dn, &Vector3::zeros())
}

/// [`error_rates`] with a constant residual accelerometer error `da` in navigation axes (m/s^2):
/// the velocity rates gain the horizontal components of `E da` ([`step_with_force`] discretises
/// these equations).
pub fn error_rates_with_force(
    p: &NavParams,
    x: &[f64; 7],
    dn: &Vector3<f64>,
    da: &Vector3<f64>,
) -> [f64; 7] {
    let [v_e, eps_n, v_n, eps_e, _, _, eps_up] = *x;
    let eps = Vector3::new(eps_n, eps_up, eps_e);
    let d = rotation_minus_identity(&eps);
    let e = Matrix3::identity() + d;
    let w_en = p.transport_rate(v_n, v_e);
    let w_up = 2.0 * p.u.y + w_en.y;
    let force = e * da;
    let dv_n = p.gravity * d[(0, 1)] - w_up * v_e + force[0];
    let dv_e = p.gravity * d[(2, 1)] + w_up * v_n + force[2];
    // vee(dE/dt E^T) = E u - u - w_en + E dn, and deps/dt = J_l(eps)^-1 vee(dE/dt E^T).
    let w = d * p.u - w_en + e * dn;
    let deps = left_jacobian_inverse(&eps) * w;
    [dv_e, deps.x, dv_n, deps.z, v_n, v_e, deps.y]
}

/// `J_l(eps)^-1`: a left perturbation `dphi` of `exp([eps x])` changes the rotation vector by
/// `J_l^-1 dphi` (its series below `|eps|^2 = 1e-8`).
pub(crate) fn left_jacobian_inverse(eps: &Vector3<f64>) -> Matrix3<f64> {
    let k = eps.cross_matrix();
    let t2 = eps.norm_squared();
    let coef = if t2 < 1e-8 {
        1.0 / 12.0 + t2 / 720.0
    } else {
        let t = t2.sqrt();
        1.0 / t2 - (1.0 + t.cos()) / (2.0 * t * t.sin())
    };
    Matrix3::identity() - k * 0.5 + k * k * coef
}

/// The computer's gyro compensation with an estimate of the coefficients.
#[derive(Debug, Clone, Copy)]
pub struct Compensation {
    inverse: Matrix3<f64>,
    offset: Vector3<f64>,
}

/// `(I + N^)` is singular: the estimate cannot be used to compensate the gyros.
#[derive(Debug, Clone, Copy, PartialEq, thiserror::Error)]
#[error("the coefficient estimate gives a singular compensation matrix I + N")]
pub struct SingularCompensation;

impl Compensation {
    /// For the estimate `est` and the true rate `omega_k` (body axes) of the orientation.
    pub fn new(est: &GyroErrors, omega_k: &Vector3<f64>) -> Result<Self, SingularCompensation> {
        Self::from_parts(&est.n_matrix(), &est.bias(), omega_k)
    }

    /// The same exact inverse for any sensor triad of the form of eq. (1): error matrix `n`,
    /// bias `bias` and true input `signal` (the accelerometers' compensation, with the specific
    /// force as the signal).
    pub fn from_parts(
        n: &Matrix3<f64>,
        bias: &Vector3<f64>,
        signal: &Vector3<f64>,
    ) -> Result<Self, SingularCompensation> {
        let omega_k = signal;
        let inverse = (Matrix3::identity() + n)
            .try_inverse()
            .filter(|m| m.iter().all(|x| x.is_finite()))
            .ok_or(SingularCompensation)?;
        Ok(Self {
            inverse,
            offset: inverse * (bias + n * omega_k),
        })
    }

    /// `omega_c - omega_k = (I + N^)^-1 (omega_k + d_omega - C^) - omega_k`, rearranged so that the
    /// large `omega_k` cancels exactly: `(I + N^)^-1 d_omega - (I + N^)^-1 (C^ + N^ omega_k)`.
    #[inline(always)]
    pub fn residual(&self, d_omega: &Vector3<f64>) -> Vector3<f64> {
        self.inverse * d_omega - self.offset
    }

    /// `(I + N^)^-1`: the linear part of [`Self::residual`].
    pub fn inverse(&self) -> &Matrix3<f64> {
        &self.inverse
    }

    /// The total gyro error behind a residual drift identified on compensated outputs:
    /// `d_omega = (I + N^) d_res + N^ omega_k + C^` (the exact inverse of [`Self::residual`]).
    pub fn reconstruct(
        est: &GyroErrors,
        residual: &Vector3<f64>,
        omega_k: &Vector3<f64>,
    ) -> Vector3<f64> {
        Self::reconstruct_parts(&est.n_matrix(), &est.bias(), residual, omega_k)
    }

    /// [`Self::reconstruct`] for any triad of the form of eq. (1) (see [`Self::from_parts`]).
    pub fn reconstruct_parts(
        n: &Matrix3<f64>,
        bias: &Vector3<f64>,
        residual: &Vector3<f64>,
        signal: &Vector3<f64>,
    ) -> Vector3<f64> {
        residual + n * residual + n * signal + bias
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::coefficients::Misalignment;
    use crate::model::error_model;
    use crate::model::lanes::{Kernel, dispatch, dispatch_portable};
    use crate::model::output_errors::output_errors;

    fn site() -> Site {
        crate::model::site::test_site(58.0)
    }

    #[test]
    fn rodrigues_matches_the_matrix_exponential() {
        for theta in [
            Vector3::new(1e-7, -2e-7, 3e-7),
            Vector3::new(2e-4, 1e-4, -3e-4),
            Vector3::new(0.3, -0.2, 0.5),
        ] {
            // exp(K) - I = sum_{n>=1} K^n / n!, summed directly (exp() - I would lose the digits).
            let k = theta.cross_matrix();
            let mut term = Matrix3::identity();
            let mut exact = Matrix3::zeros();
            for n in 1..30 {
                term = term * k / n as f64;
                exact += term;
            }
            let got = rotation_minus_identity(&theta);
            let scale = theta.norm();
            assert!((got - exact).abs().max() <= 1e-15 * scale, "{theta}");
        }
    }

    #[test]
    fn linear_model_is_the_jacobian_of_the_computer() {
        // Central differences of the nonlinear error dynamics at rest equal A entry by entry.
        let st = site();
        let p = NavParams::new(&st, 0.01, false);
        let a = error_model::full(&st);
        let steps = [1e-3, 1e-6, 1e-3, 1e-6, 1.0, 1.0, 1e-6]; // m/s, rad, m/s, rad, m, m, rad
        let zero = Vector3::zeros();
        for (j, &hj) in steps.iter().enumerate() {
            let mut xp = [0.0; 7];
            let mut xm = [0.0; 7];
            xp[j] = hj;
            xm[j] = -hj;
            let fp = error_rates(&p, &xp, &zero);
            let fm = error_rates(&p, &xm, &zero);
            for i in 0..7 {
                let fd = (fp[i] - fm[i]) / (2.0 * hj);
                let exact = a[(i, j)];
                if exact == 0.0 {
                    assert!(fd.abs() < 1e-20, "A[{i},{j}] = 0 but FD gives {fd:e}");
                } else {
                    let rel = ((fd - exact) / exact).abs();
                    assert!(rel < 1e-8, "A[{i},{j}] = {exact:e}, FD {fd:e}, rel {rel:e}");
                }
            }
        }
        // The drift enters as F = (0, dw_n, 0, dw_e, 0, 0, dw_up).
        let x0 = [0.0; 7];
        let dn = Vector3::new(1e-7, 2e-7, 3e-7);
        let f = error_rates(&p, &x0, &dn);
        assert_eq!(f, [0.0, 1e-7, 0.0, 3e-7, 0.0, 0.0, 2e-7]);
        assert_eq!(f.as_slice(), (error_model::drift_input() * dn).as_slice());
    }

    #[test]
    fn accelerometer_terms_are_the_jacobian_of_the_computer() {
        // Issue 16: with a residual accelerometer error the computer's rates still have the
        // Jacobian A in X (at rest), and their Jacobian in the accelerometer error is B_a.
        let st = site();
        let p = NavParams::new(&st, 0.01, false);
        let b = error_model::accelerometer_input();
        let zero = Vector3::zeros();
        let x0 = [0.0; 7];
        for j in 0..3 {
            let h = 1e-4;
            let mut dp = zero;
            dp[j] = h;
            let fp = error_rates_with_force(&p, &x0, &zero, &dp);
            let fm = error_rates_with_force(&p, &x0, &zero, &(-dp));
            for i in 0..7 {
                let fd = (fp[i] - fm[i]) / (2.0 * h);
                assert!(
                    (fd - b[(i, j)]).abs() < 1e-12,
                    "B_a[{i},{j}] = {}, FD {fd:e}",
                    b[(i, j)]
                );
            }
        }
        // With a constant accelerometer error the Jacobian in X is A plus the derivative of the
        // second-order term (E - I) d_a, which is e_k x d_a for attitude error component k.
        let a = error_model::full(&st);
        let da = Vector3::new(3e-4, -2e-4, 5e-4);
        let steps = [1e-3, 1e-6, 1e-3, 1e-6, 1.0, 1.0, 1e-6];
        for (j, &hj) in steps.iter().enumerate() {
            let (mut xp, mut xm) = ([0.0; 7], [0.0; 7]);
            xp[j] = hj;
            xm[j] = -hj;
            let fp = error_rates_with_force(&p, &xp, &zero, &da);
            let fm = error_rates_with_force(&p, &xm, &zero, &da);
            // X's attitude states eps_n, eps_e, eps_up are nav components 0, 2, 1.
            let extra = match j {
                1 | 3 | 6 => {
                    let k = [0, 0, 0, 2, 0, 0, 1][j];
                    let mut e_k = Vector3::zeros();
                    e_k[k] = 1.0;
                    e_k.cross(&da)
                }
                _ => Vector3::zeros(),
            };
            for i in 0..7 {
                let fd = (fp[i] - fm[i]) / (2.0 * hj);
                let expected = a[(i, j)]
                    + match i {
                        0 => extra[2],
                        2 => extra[0],
                        _ => 0.0,
                    };
                let allowed = 1e-8 * expected.abs() + 1e-15;
                assert!(
                    (fd - expected).abs() <= allowed,
                    "d rate {i} / d X {j}: {expected:e}, FD {fd:e}"
                );
            }
        }
        // The discrete step integrates these rates: the velocity gains d_a h over one step.
        let mut x = NavState::at_rest(zero);
        let p = NavParams::new(&st, 0.01, true);
        step_with_force(&p, &mut x, &zero, &da);
        assert!(
            (x.v_n - da.x * 0.01).abs() < 1e-12 * da.x.abs(),
            "{}",
            x.v_n
        );
        assert!(
            (x.v_e - da.z * 0.01).abs() < 1e-12 * da.z.abs(),
            "{}",
            x.v_e
        );
        // The lanes and the single step agree with a force too.
        let mut y = NavState::at_rest(Vector3::new(1e-4, 0.0, -2e-4));
        let mut lanes = NavLanes::<f64>::new(&p, |_| y);
        for _ in 0..100 {
            step_with_force(&p, &mut y, &zero, &da);
            lanes.step_with_force(&p, [0.0; 3], [da.x, da.y, da.z]);
        }
        assert_eq!(lanes.state(0), y);
    }

    #[test]
    fn step_is_consistent_with_the_error_dynamics() {
        // (x(h) - x(0))/h - rates(x(0)) shrinks like h: the step integrates error_rates.
        let st = site();
        let dn = Vector3::new(3e-7, -2e-7, 5e-7);
        let x0 = NavState {
            attitude: DeltaQuat::from_rotation_vector(&Vector3::new(2e-4, -1e-4, 3e-4)),
            v_n: 0.02,
            v_e: -0.03,
            r_n: 5.0,
            r_e: -7.0,
        };
        let rates = error_rates(&NavParams::new(&st, 1.0, false), &output_errors(&x0), &dn);
        let defect = |h: f64| {
            let p = NavParams::new(&st, h, false);
            let mut x = x0;
            step(&p, &mut x, &dn);
            let (a, b) = (output_errors(&x), output_errors(&x0));
            (0..7)
                .map(|i| ((a[i] - b[i]) / h - rates[i]).abs() / rates[i].abs().max(1e-12))
                .fold(0.0, f64::max)
        };
        let (d1, d2) = (defect(1e-2), defect(1e-3));
        assert!(d2 < 2e-3, "defect {d2:e}");
        assert!(d1 / d2 > 8.0, "first order at least: {d1:e} -> {d2:e}");
    }

    #[test]
    fn yaw_reset_zeroes_the_up_error_and_keeps_the_tilt() {
        let mut q = DeltaQuat::from_rotation_vector(&Vector3::new(1e-3, 4e-4, -2e-3));
        let before = q.rotation_vector();
        q.reset_yaw();
        let after = q.rotation_vector();
        assert_eq!(after.y, 0.0);
        // Still a unit quaternion.
        // |q|^2 - 1 in delta form.
        let defect = 2.0 * q.s + q.s * q.s + q.v.norm_squared();
        assert!(defect.abs() < 1e-20, "{defect:e}");
        // The tilt changes only at second order.
        assert!((after.x - before.x).abs() < 1e-6 && (after.z - before.z).abs() < 1e-6);
        // It equals a left rotation about Up (matrix check).
        let e_before =
            Matrix3::identity() + DeltaQuat::from_rotation_vector(&before).matrix_minus_identity();
        let e_after = Matrix3::identity() + q.matrix_minus_identity();
        let r = e_after * e_before.transpose();
        assert!(
            (r[(0, 1)].abs() + r[(1, 0)].abs() + r[(1, 2)].abs() + r[(2, 1)].abs()) < 1e-15,
            "{r}"
        );
    }

    /// `steps` steps of `V::N` navigators in lanes, against [`step`] on each (lane `l` of the
    /// batch is navigator `l` of `starts`); returns the number of steps compared.
    struct Lockstep<'a> {
        p: &'a NavParams,
        starts: &'a [NavState; MAX_LANES],
        steps: usize,
    }

    impl Kernel for &Lockstep<'_> {
        type Output = usize;
        #[inline(always)]
        fn run<V: Lanes>(self) -> usize {
            let drift = |l: usize, i: usize| {
                let f = i as f64 * 1e-3 + l as f64;
                Vector3::new(1e-6 * f.sin(), 2e-7 * (l as f64 - 3.0), -3e-6 * f.cos())
            };
            let mut compared = 0;
            for base in (0..MAX_LANES).step_by(V::N) {
                let mut scalar: Vec<NavState> = self.starts[base..base + V::N].to_vec();
                let mut nav = NavLanes::<V>::new(self.p, |l| scalar[l]);
                for i in 0..self.steps {
                    let dn: Vec<_> = (0..V::N).map(|l| drift(base + l, i)).collect();
                    for (x, d) in scalar.iter_mut().zip(&dn) {
                        step(self.p, x, d);
                    }
                    nav.step(self.p, std::array::from_fn(|k| V::from_fn(|l| dn[l][k])));
                    let eps = nav.rotation_vectors();
                    let vp = nav.velocities_and_positions();
                    for (l, x) in scalar.iter().enumerate() {
                        assert_eq!(nav.state(l), *x, "lane {l} of {}, step {i}", V::N);
                        let e = x.attitude.rotation_vector();
                        assert_eq!(
                            eps.map(|e| e.lane(l).to_bits()),
                            [e.x, e.y, e.z].map(f64::to_bits)
                        );
                        assert_eq!(vp.map(|v| v.lane(l)), [x.v_n, x.v_e, x.r_n, x.r_e]);
                    }
                    compared += 1;
                }
            }
            compared
        }
    }

    #[test]
    fn steps_in_lanes_equal_single_steps_bit_for_bit_at_every_width() {
        let st = site();
        // Lanes 1, 2, 6 and 13 start far outside the series ranges (|s| > 1e-6 and a rotation vector
        // beyond 1e-3 rad): their steps take the exact branches, and the batch must fall back to
        // them without changing the other lanes.
        let starts: [NavState; MAX_LANES] = std::array::from_fn(|l| {
            let b = if matches!(l, 1 | 2 | 6 | 13) {
                2e-2
            } else {
                1e-4 * (l as f64 + 1.0)
            };
            NavState::at_rest(Vector3::new(b, -0.5 * b, 0.3 * b))
        });
        for yaw_reset in [true, false] {
            let p = NavParams::new(&st, 0.01, yaw_reset);
            let run = Lockstep {
                p: &p,
                starts: &starts,
                steps: 1500,
            };
            for lanes in [1, 2, 4, 8, 16] {
                assert_eq!(
                    dispatch(lanes, &run),
                    MAX_LANES / lanes * 1500,
                    "yaw_reset {yaw_reset}"
                );
                assert_eq!(dispatch_portable(lanes, &run), MAX_LANES / lanes * 1500);
            }
        }
    }

    #[test]
    fn delta_quaternions_are_rotation_matrices() {
        let a = Vector3::new(3e-7, -1e-7, 2e-7);
        let b = Vector3::new(0.2, -0.1, 0.4);
        for theta in [a, b, Vector3::new(1e-4, 5e-4, -2e-4)] {
            let q = DeltaQuat::from_rotation_vector(&theta);
            let exact = rotation_minus_identity(&theta);
            assert!(
                (q.matrix_minus_identity() - exact).abs().max() <= 1e-15 * theta.norm(),
                "{theta}"
            );
            assert!((q.rotation_vector() - theta).norm() <= 1e-15 * theta.norm());
        }
        // The product composes like the matrices: R(pq) = R(p) R(q).
        let (p, q) = (
            DeltaQuat::from_rotation_vector(&a),
            DeltaQuat::from_rotation_vector(&b),
        );
        let i = Matrix3::identity();
        let m = (i + p.matrix_minus_identity()) * (i + q.matrix_minus_identity()) - i;
        assert!((p.mul(&q).matrix_minus_identity() - m).abs().max() < 1e-15);
        let [fn_, fe] = q.tilt_of_up();
        let col = q.matrix_minus_identity().column(1).into_owned();
        assert!((fn_ - col.x).abs() < 1e-16 && (fe - col.z).abs() < 1e-16);
    }

    #[test]
    fn tilt_grows_by_the_drift_and_oscillates_at_the_schuler_rate() {
        // Linear theory: a constant north drift b gives eps_n ~ b t for t << Schuler period, and
        // the east velocity error then grows as g b t^2 / 2.
        let st = site();
        let p = NavParams::new(&st, 0.01, true);
        let b = 1e-7;
        let mut x = NavState::at_rest(Vector3::zeros());
        let n = 1000; // 10 s
        for _ in 0..n {
            step(&p, &mut x, &Vector3::new(b, 0.0, 0.0));
        }
        let t = n as f64 * p.dt;
        let eps = x.attitude.rotation_vector();
        assert!(((eps.x - b * t) / (b * t)).abs() < 1e-3, "{eps}");
        let expected_ve = st.gravity_m_s2 * b * t * t / 2.0;
        assert!(
            ((x.v_e - expected_ve) / expected_ve).abs() < 1e-3,
            "{}",
            x.v_e
        );
    }

    #[test]
    fn compensation_and_reconstruction_are_exact_inverses() {
        let est = GyroErrors {
            scale_factor: [0.02, -0.01, 0.03],
            bias_rad_s: [1e-7, 2e-7, -3e-7],
            misalignment_rad: Misalignment {
                xy: 1e-4,
                yx: -2e-4,
                zx: 3e-4,
                xz: 4e-5,
                yz: 5e-5,
                zy: 6e-4,
            },
        };
        let truth = GyroErrors {
            scale_factor: [0.021, -0.011, 0.031],
            ..est
        };
        let wk = Vector3::new(3e-5, -5e-5, 2e-5);
        let comp = Compensation::new(&est, &wk).unwrap();
        let d_omega = truth.systematic_error(&wk);
        // Direct: compensate the full output, subtract the true rate.
        let n = est.n_matrix();
        let direct =
            (Matrix3::identity() + n).try_inverse().unwrap() * (wk + d_omega - est.bias()) - wk;
        let res = comp.residual(&d_omega);
        assert!((res - direct).norm() < 1e-20, "{res} {direct}");
        let back = Compensation::reconstruct(&est, &res, &wk);
        assert!((back - d_omega).norm() <= 1e-21, "{back} vs {d_omega}");
        // Exact compensation leaves no residual.
        let exact = Compensation::new(&truth, &wk).unwrap();
        assert!(exact.residual(&d_omega).norm() < 1e-21);
    }

    #[test]
    fn singular_estimate_is_an_error() {
        let est = GyroErrors {
            scale_factor: [-1.0, 0.0, 0.0],
            ..GyroErrors::zero()
        };
        assert_eq!(
            Compensation::new(&est, &Vector3::zeros()).unwrap_err(),
            SingularCompensation
        );
    }
}
