//! Gyro noise models of IEEE Std 952 beyond the paper's white noise: bias instability (a
//! first-order Gauss-Markov process), rate random walk, quantization, and correlation between the
//! axes' white noise. Pure numerics: the random generators come from the caller
//! ([`crate::model::imu`] derives them from [`crate::model::streams`]).
//!
//! Units: everything here is SI (rad, rad/s, s), per gyro (body) axis x, y, z. The configuration
//! gives the IEEE Std 952 units and converts them once ([`crate::model::units`]):
//!
//! | model | configuration key | IEEE unit | SI | conversion |
//! |---|---|---|---|---|
//! | white rate noise (angle random walk N) | `noise.arw_deg_sqrt_h` | deg/sqrt(h) | rad/sqrt(s) | x (pi/180) / 60; sigma per sample = N sqrt(rate_hz) |
//! | bias instability, GM std | `noise.bias_instability.sigma_deg_per_h` | deg/h | rad/s | x (pi/180) / 3600 |
//! | bias instability, correlation time | `noise.bias_instability.tau_s` | s | s | |
//! | rate random walk K | `noise.rrw_deg_per_h_sqrt_h` | deg/h/sqrt(h) | rad/s/sqrt(s) | x (pi/180) / 3600 / 60 |
//! | quantization Q | `noise.quantization_arcsec` | arcsec | rad | x (pi/180) / 3600 |
//!
//! Each process is discretised exactly at the sample interval `dt`, so its statistics do not
//! depend on the sample rate:
//!
//! - **Bias instability** `b` (Gauss-Markov, std `sigma`, correlation time `tau`):
//!   `b_{k+1} = phi b_k + sigma sqrt(1 - phi^2) w_k`, `phi = exp(-dt/tau)`, started stationary
//!   (`b_0 = sigma w`), so `Var b_k = sigma^2` for every k and every rate, and
//!   `Cov(b_k, b_{k+j}) = sigma^2 exp(-j dt/tau)`. Its Allan deviation at averaging time `T` rises as
//!   `sigma sqrt(2 T / (3 tau))` (a rate random walk at `T << tau`), peaks at `0.617 sigma` near
//!   `T = 1.89 tau` and falls as `sigma sqrt(2 tau / T)` (white noise at `T >> tau`)
//!   ([`crate::analysis::allan::theory`]); a GM with `sigma = 1.076 B` peaks at the
//!   `0.664 B` floor of flicker bias instability B.
//! - **Rate random walk** `r`: `r_{k+1} = r_k + K sqrt(dt) w_k`, `r_0 = 0` (the turn-on bias is the
//!   truth's `C_d`); each sample is the walk after its step.
//! - **Quantization**: the gyro outputs whole angle quanta `S = sqrt(12) Q` (IEEE Std 952 defines
//!   `Q = S / sqrt(12)`, the std of a uniform rounding error). The true angle increment of a sample
//!   (its full rate, Earth rate included, times `dt`) is added to the remainder carried from the
//!   previous samples; the output is the whole quanta of the sum, and the rest is carried. So the
//!   angle error is bounded (`-S < error <= 0`) and the rate error of a sample is
//!   `(rem_k - rem_{k+1}) S / dt`. The remainder starts uniform in `[0, 1)` quanta (stationary).
//!   Where the other noise per sample (`sigma dt`) is at least about `S`, the rounding errors
//!   are independent and uniform, and the Allan deviation is `sqrt(3) Q / tau`.
//! - **Correlated white noise**: the unit normals of the white noise are multiplied by the
//!   lower Cholesky factor `L` of the 3x3 correlation matrix `R` (`L L^T = R`), so each axis keeps
//!   its standard deviation and `Corr(z_i, z_j) = R_ij`.
//!
//! The processes add: `d_omega = C_d + N_d omega_k + sigma L z + b + r + q`, where `q` is the
//! quantization error of the sum of everything else.

use nalgebra::{Matrix3, Vector3};
use rand::{Rng, RngExt};
use rand_distr::{Distribution, StandardNormal};

/// A first-order Gauss-Markov process per axis, SI units.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GaussMarkov {
    /// Stationary standard deviation per axis, rad/s.
    pub sigma_rad_s: [f64; 3],
    /// Correlation time per axis, s.
    pub tau_s: [f64; 3],
}

/// The noise besides the white noise of the grid, SI units, per gyro axis.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct NoiseModel {
    /// Lower Cholesky factor of the white noise's correlation matrix; `None`: independent axes.
    pub white_cholesky: Option<Matrix3<f64>>,
    /// Bias instability; `None`: none.
    pub bias_instability: Option<GaussMarkov>,
    /// Rate random walk coefficient K per axis, rad/s/sqrt(s); `None`: none.
    pub rate_random_walk: Option<[f64; 3]>,
    /// Quantization noise coefficient Q per axis, rad (angle quantum `sqrt(12) Q`); `None`: none.
    pub quantization_rad: Option<[f64; 3]>,
}

impl NoiseModel {
    /// White noise only, independent axes: the paper's model.
    pub fn white() -> Self {
        Self::default()
    }

    /// Whether this is the paper's model (the sweep then takes its fast white-noise path).
    pub fn is_white(&self) -> bool {
        *self == Self::default()
    }
}

/// Why a correlation matrix is refused.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum CorrelationError {
    /// An entry (row, column, value) is NaN or infinite.
    #[error("entry [{0}][{1}] = {2} is not finite")]
    NotFinite(usize, usize, f64),
    /// A diagonal entry (index, value) is not 1.
    #[error("diagonal entry [{0}][{0}] = {1} must be 1 (a correlation matrix)")]
    Diagonal(usize, f64),
    /// Entries (row, column) and (column, row) differ.
    #[error("not symmetric: [{0}][{1}] = {2} but [{1}][{0}] = {3}")]
    NotSymmetric(usize, usize, f64, f64),
    /// An entry (row, column, value) is not a correlation.
    #[error("entry [{0}][{1}] = {2} is outside [-1, 1]")]
    OutOfRange(usize, usize, f64),
    /// The Cholesky factorisation fails at a pivot (index, squared pivot).
    #[error(
        "not positive definite (Cholesky pivot {0} is {1:.3e}); lower the correlations so that the matrix has only positive eigenvalues"
    )]
    NotPositiveDefinite(usize, f64),
}

/// Smallest accepted Cholesky pivot (squared) of a correlation matrix: below it the matrix is
/// singular to working precision.
const MIN_PIVOT: f64 = 1e-10;

/// The lower Cholesky factor `L` of a correlation matrix `R` (`L L^T = R`), validated: finite,
/// symmetric, unit diagonal, entries in [-1, 1], positive definite.
#[allow(clippy::needless_range_loop)] // symmetric index arithmetic reads best as indices
pub fn correlation_cholesky(r: &[[f64; 3]; 3]) -> Result<Matrix3<f64>, CorrelationError> {
    for (i, row) in r.iter().enumerate() {
        for (j, &v) in row.iter().enumerate() {
            if !v.is_finite() {
                return Err(CorrelationError::NotFinite(i, j, v));
            }
        }
    }
    for i in 0..3 {
        if (r[i][i] - 1.0).abs() > 1e-12 {
            return Err(CorrelationError::Diagonal(i, r[i][i]));
        }
        for j in 0..3 {
            if (r[i][j] - r[j][i]).abs() > 1e-12 {
                return Err(CorrelationError::NotSymmetric(i, j, r[i][j], r[j][i]));
            }
            if r[i][j].abs() > 1.0 {
                return Err(CorrelationError::OutOfRange(i, j, r[i][j]));
            }
        }
    }
    let mut l = Matrix3::zeros();
    for j in 0..3 {
        let mut d = r[j][j];
        for k in 0..j {
            d -= l[(j, k)] * l[(j, k)];
        }
        if d <= MIN_PIVOT {
            return Err(CorrelationError::NotPositiveDefinite(j, d));
        }
        l[(j, j)] = d.sqrt();
        for i in j + 1..3 {
            let mut s = r[i][j];
            for k in 0..j {
                s -= l[(i, k)] * l[(j, k)];
            }
            l[(i, j)] = s / l[(j, j)];
        }
    }
    Ok(l)
}

fn normals<R: Rng>(rng: &mut R) -> Vector3<f64> {
    Vector3::new(
        StandardNormal.sample(rng),
        StandardNormal.sample(rng),
        StandardNormal.sample(rng),
    )
}

/// The exactly discretised Gauss-Markov process of one record, three axes.
#[derive(Debug, Clone)]
pub struct GaussMarkovProcess<R> {
    phi: Vector3<f64>,
    drive: Vector3<f64>,
    x: Vector3<f64>,
    rng: R,
}

impl<R: Rng> GaussMarkovProcess<R> {
    /// Started from its stationary distribution.
    pub fn new(p: &GaussMarkov, dt: f64, mut rng: R) -> Self {
        let sigma = Vector3::from(p.sigma_rad_s);
        let phi = Vector3::from(p.tau_s.map(|tau| (-dt / tau).exp()));
        // sqrt(1 - phi^2) through expm1: exact also where dt << tau (phi near 1).
        let drive = Vector3::from(std::array::from_fn(|i| {
            sigma[i] * (-(-2.0 * dt / p.tau_s[i]).exp_m1()).sqrt()
        }));
        let x = sigma.component_mul(&normals(&mut rng));
        Self { phi, drive, x, rng }
    }

    /// This sample's value, then one step.
    #[inline(always)]
    pub fn sample(&mut self) -> Vector3<f64> {
        let out = self.x;
        let w = normals(&mut self.rng);
        self.x = self.phi.component_mul(&self.x) + self.drive.component_mul(&w);
        out
    }
}

/// The rate random walk of one record, three axes.
#[derive(Debug, Clone)]
pub struct RandomWalk<R> {
    step: Vector3<f64>,
    x: Vector3<f64>,
    rng: R,
}

impl<R: Rng> RandomWalk<R> {
    /// A rate random walk of coefficients `k` (rad/s/sqrt(s), per axis) sampled every `dt` s,
    /// starting at zero, drawing from `rng`.
    pub fn new(k: &[f64; 3], dt: f64, rng: R) -> Self {
        Self {
            step: Vector3::from(*k) * dt.sqrt(),
            x: Vector3::zeros(),
            rng,
        }
    }

    /// One step, then this sample's value.
    #[inline(always)]
    pub fn sample(&mut self) -> Vector3<f64> {
        self.x += self.step.component_mul(&normals(&mut self.rng));
        self.x
    }
}

/// The angle quantizer of one record, three axes.
#[derive(Debug, Clone)]
pub struct Quantizer {
    /// Angle quantum per axis, rad.
    quantum: Vector3<f64>,
    /// `dt / quantum`: rate to quanta per sample.
    per_quantum: Vector3<f64>,
    /// `quantum / dt`: quanta per sample to rate.
    rate_of_quantum: Vector3<f64>,
    /// Carried angle, in quanta, in `[0, 1)`.
    remainder: Vector3<f64>,
}

impl Quantizer {
    /// Quantization noise coefficients `q` (rad, IEEE's Q); the remainder starts uniform.
    pub fn new<R: Rng>(q: &[f64; 3], dt: f64, rng: &mut R) -> Self {
        let quantum = Vector3::from(q.map(|q| q * 12f64.sqrt()));
        Self {
            quantum,
            // An axis without quantization (quantum 0) carries nothing and has no error.
            per_quantum: quantum.map(|s| if s > 0.0 { dt / s } else { 0.0 }),
            rate_of_quantum: quantum.map(|s| s / dt),
            remainder: Vector3::from(std::array::from_fn(|_| rng.random::<f64>())),
        }
    }

    /// The angle quantum per axis, rad.
    pub fn quantum(&self) -> Vector3<f64> {
        self.quantum
    }

    /// The quantization error (output minus true rate) of a sample whose true mean rate is
    /// `rate`, rad/s; carries the remainder to the next sample.
    #[inline(always)]
    pub fn error(&mut self, rate: &Vector3<f64>) -> Vector3<f64> {
        let mut err = Vector3::zeros();
        for i in 0..3 {
            let total = self.remainder[i] + rate[i] * self.per_quantum[i];
            let rest = total - total.floor();
            err[i] = (self.remainder[i] - rest) * self.rate_of_quantum[i];
            self.remainder[i] = rest;
        }
        err
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;
    use rand_xoshiro::Xoshiro256PlusPlus;

    fn rng(seed: u64) -> Xoshiro256PlusPlus {
        Xoshiro256PlusPlus::seed_from_u64(seed)
    }

    #[test]
    fn cholesky_reproduces_the_matrix_and_refuses_bad_ones() {
        let r = [[1.0, 0.5, -0.2], [0.5, 1.0, 0.3], [-0.2, 0.3, 1.0]];
        let l = correlation_cholesky(&r).unwrap();
        let back = l * l.transpose();
        for i in 0..3 {
            for j in 0..3 {
                assert!((back[(i, j)] - r[i][j]).abs() < 1e-15);
                if j > i {
                    assert_eq!(l[(i, j)], 0.0);
                }
            }
        }
        let e = correlation_cholesky(&[[1.0, 0.9, 0.9], [0.9, 1.0, -0.9], [0.9, -0.9, 1.0]]);
        assert!(
            matches!(e, Err(CorrelationError::NotPositiveDefinite(..))),
            "{e:?}"
        );
        let e = correlation_cholesky(&[[1.0, 1.0, 0.0], [1.0, 1.0, 0.0], [0.0, 0.0, 1.0]]);
        assert!(
            matches!(e, Err(CorrelationError::NotPositiveDefinite(1, _))),
            "{e:?}"
        );
        let e = correlation_cholesky(&[[1.0, 0.5, 0.0], [0.4, 1.0, 0.0], [0.0, 0.0, 1.0]]);
        assert!(
            matches!(e, Err(CorrelationError::NotSymmetric(..))),
            "{e:?}"
        );
        let e = correlation_cholesky(&[[2.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]]);
        assert!(matches!(e, Err(CorrelationError::Diagonal(0, _))), "{e:?}");
        let e = correlation_cholesky(&[[1.0, 1.5, 0.0], [1.5, 1.0, 0.0], [0.0, 0.0, 1.0]]);
        assert!(matches!(e, Err(CorrelationError::OutOfRange(..))), "{e:?}");
    }

    /// The sample variance of `x` at a fixed sample index over independent records, and of
    /// lag-j products: both must match the stationary law at any rate.
    fn gm_moments(rate_hz: f64, tau: f64, lag_s: f64, records: u64) -> (f64, f64) {
        let sigma = 2.0;
        let p = GaussMarkov {
            sigma_rad_s: [sigma; 3],
            tau_s: [tau; 3],
        };
        let dt = 1.0 / rate_hz;
        let lag = (lag_s * rate_hz).round() as usize;
        let (mut v, mut c) = (0.0, 0.0);
        for seed in 0..records {
            let mut g = GaussMarkovProcess::new(&p, dt, rng(seed));
            // Skip a while: a stationary start means the variance is sigma^2 from sample 0 on,
            // so any index will do; take a late one to show it stays so.
            for _ in 0..lag {
                g.sample();
            }
            let a = g.sample();
            for _ in 1..lag {
                g.sample();
            }
            let b = g.sample();
            v += a.component_mul(&a).sum() / 3.0;
            c += a.component_mul(&b).sum() / 3.0;
        }
        let n = records as f64;
        (v / n / (sigma * sigma), c / n / (sigma * sigma))
    }

    #[test]
    fn gauss_markov_variance_is_the_same_at_100_hz_and_1000_hz() {
        // tau = 0.05 s is 5 samples at 100 Hz: an Euler discretisation would give a variance
        // 1/(1 - dt/(2 tau)) = 1.11 times too large there, and 1.01 at 1000 Hz.
        // 3 x 20 000 independent values (axes independent): the sample variance of unit normals
        // has relative std sqrt(2 / 60 000) = 0.58 %; 5 of them is the tolerance.
        let records = 20_000;
        let tol = 5.0 * (2.0 / (3.0 * records as f64)).sqrt();
        let tau = 0.05;
        let lag = 0.05;
        let (v100, c100) = gm_moments(100.0, tau, lag, records);
        let (v1000, c1000) = gm_moments(1000.0, tau, lag, records);
        for v in [v100, v1000] {
            assert!((v - 1.0).abs() < tol, "variance/sigma^2 {v}, tol {tol}");
        }
        assert!(
            (v100 - v1000).abs() < tol * 2f64.sqrt(),
            "{v100} vs {v1000}"
        );
        // Lag covariance exp(-lag/tau) = e^-1 at both rates; the std of a product of two
        // unit normals with correlation rho is sqrt(1 + rho^2).
        let rho = (-lag / tau).exp();
        let ctol = 5.0 * ((1.0 + rho * rho) / (3.0 * records as f64)).sqrt();
        for c in [c100, c1000] {
            assert!(
                (c - rho).abs() < ctol,
                "lag covariance {c} vs {rho}, tol {ctol}"
            );
        }
    }

    #[test]
    fn random_walk_variance_grows_linearly() {
        // Var r(t) = K^2 t, over 4000 records x 3 axes: relative std sqrt(2/12000).
        let k = [3.0; 3];
        let dt = 0.01;
        let n = 4000;
        let steps = 500;
        let mut v = 0.0;
        for seed in 0..n {
            let mut w = RandomWalk::new(&k, dt, rng(seed));
            let mut x = Vector3::zeros();
            for _ in 0..steps {
                x = w.sample();
            }
            v += x.component_mul(&x).sum() / 3.0;
        }
        let v = v / n as f64 / (9.0 * steps as f64 * dt);
        assert!(
            (v - 1.0).abs() < 5.0 * (2.0 / (3.0 * n as f64)).sqrt(),
            "{v}"
        );
    }

    #[test]
    fn quantized_angle_error_stays_bounded_and_the_output_is_whole_quanta() {
        let q = [1e-6, 2e-6, 5e-7];
        let dt = 0.01;
        let mut r = rng(5);
        let mut quant = Quantizer::new(&q, dt, &mut r);
        let s = quant.quantum();
        let (mut angle_true, mut angle_out) = (Vector3::zeros(), Vector3::<f64>::zeros());
        let start = quant.remainder;
        for k in 0..100_000 {
            let rate = Vector3::new(7e-5, -3e-5, 1e-4) + normals(&mut r) * 1e-4;
            let e = quant.error(&rate);
            angle_true += rate * dt;
            angle_out += (rate + e) * dt;
            // The output increment is a whole number of quanta.
            for i in 0..3 {
                let quanta = (rate[i] + e[i]) * dt / s[i];
                assert!(
                    (quanta - quanta.round()).abs() < 1e-6,
                    "sample {k}: {quanta}"
                );
            }
        }
        // Angle error = (start remainder - remainder) quanta: within one quantum, always.
        for i in 0..3 {
            let err = angle_out[i] - angle_true[i];
            let expected = (start[i] - quant.remainder[i]) * s[i];
            assert!(err.abs() < s[i], "axis {i}: {err} vs quantum {}", s[i]);
            assert!((err - expected).abs() < 1e-3 * s[i], "{err} vs {expected}");
        }
    }
}
