//! The Cramér-Rao bound of the calibration scheme: the smallest covariance that any unbiased
//! estimator of the gyro error coefficients can have, given the gyro samples of the experiment.
//!
//! # The model
//! The accelerometers are ideal and the table is known, so the navigation errors are functions of
//! the gyro samples: every method (paper, traditional, any solver) is an estimator from those
//! samples. In orientation `k` (body axes) each sample is `y_k(i) = omega_k + N omega_k + C +
//! n_k(i)`, linear in the twelve coefficients `theta = (N, C)` of eq. (1), with the gyro noise
//! `n_k` Gaussian of the configured covariance ([`crate::model::prediction::covariance`] states
//! it, the quantization as white angle noise), independent between orientations and records. So
//! the model is linear-Gaussian and its Fisher information is
//!
//! ```text
//! J = sum_k H_k^T S H_k,   H_k theta = N omega_k + C,   S = X^T Sigma^-1 X,   X = (I_3, ..., I_3)^T
//! ```
//!
//! where `S` (3x3) is the information one record carries about a constant drift: for white noise
//! `S = N (sigma^2 R)^-1` (the covariance of the generalised least-squares mean is `S^-1`), under
//! colored noise its generalised form, computed here by the prediction-error decomposition of a
//! Kalman filter on the noise processes (the "augmented" filter of regression effects: the
//! innovations `e_i` of the regressor columns `X` and their covariances `F_i` give
//! `X^T Sigma^-1 X = sum_i e_i^T F_i^-1 e_i`, exactly, in `O(N)`). With sensor alignment the
//! alignment record adds its own `S`. The bound of a quantity `q = g^T theta` is `g^T J^-1 g`
//! (the covariance of the generalised least-squares estimate of `theta`), exact for this model.
//!
//! Reference: S. M. Kay, *Fundamentals of Statistical Signal Processing: Estimation Theory*
//! (1993), thm. 4.1 and ch. 6 (linear model, BLUE); P. de Jong, "The diffuse Kalman filter",
//! *Ann. Statist.* 19 (1991) (innovations of regression effects).
//!
//! # The noise state of the filter
//! Per body axis `(b, r, a, a_prev)`: the Gauss-Markov bias `b` (stationary start, `b' = phi b +
//! w`), the rate random walk `r` (`r(1) ~ N(0, K^2 dt)`, `r' = r + w`), the quantization angle
//! `a(i)` (independent, variance `Q^2`) and its previous value; the sample noise is
//! `n = b + r + (a_prev - a) / dt + sigma L z`. Without correlation between the axes' white noise,
//! or with the same colored parameters on every axis (then the eigenvectors of `R` decouple the
//! axes), one scalar filter per axis; otherwise one filter of the 12 states.

use nalgebra::{Matrix3, SMatrix, SVector, Vector3};

use crate::model::coefficients::{GyroErrors, Quantity};
use crate::model::noise::NoiseModel;
use crate::model::site::Site;
use crate::model::turntable::Orientation;

/// Parameters: `N` row by row, then `C / Omega_0` (scaled like the vector solver's unknowns).
const PARAMS: usize = 12;

/// A singular value of the Fisher information below this, relative to the largest, is zero.
const RANK_TOLERANCE: f64 = 1e-10;

/// The Fisher information (3x3, (rad/s)^-2) that one gyro record of `samples` samples carries
/// about a constant drift, with white noise of per-sample std `sigma_rad_s` and the processes of
/// `model`, sample interval `dt_s`. `None` when the record has no noise at all (the information
/// is unbounded and the bound zero).
pub fn record_information(
    sigma_rad_s: f64,
    model: &NoiseModel,
    dt_s: f64,
    samples: usize,
) -> Option<Matrix3<f64>> {
    let r = model
        .white_cholesky
        .map_or(Matrix3::identity(), |l| l * l.transpose());
    let colored = NoiseModel {
        white_cholesky: None,
        ..*model
    };
    if colored.is_white() {
        let cov = r * (sigma_rad_s * sigma_rad_s);
        return cov.try_inverse().map(|inv| inv * samples as f64);
    }
    let (rotation, variances) = if model.white_cholesky.is_none() {
        (
            Matrix3::identity(),
            Vector3::repeat(sigma_rad_s * sigma_rad_s),
        )
    } else if isotropic(model) {
        let eig = r.symmetric_eigen();
        (
            eig.eigenvectors,
            eig.eigenvalues * (sigma_rad_s * sigma_rad_s),
        )
    } else {
        return joint_information(sigma_rad_s, &r, model, dt_s, samples);
    };
    // Decoupled axes (in the eigenvector basis of R): one scalar filter each.
    let mut diag = Vector3::zeros();
    for j in 0..3 {
        // Isotropic or uncorrelated: axis j's colored parameters (all equal when rotated).
        diag[j] = scalar_information(&Axis::of(model, j, dt_s, variances[j]), dt_s, samples)?;
    }
    Some(rotation * Matrix3::from_diagonal(&diag) * rotation.transpose())
}

/// The same colored parameters on every axis: the processes are then isotropic, and any rotation
/// of the axes leaves them independent with the same statistics.
fn isotropic(m: &NoiseModel) -> bool {
    let same = |v: &[f64; 3]| v[0] == v[1] && v[1] == v[2];
    m.bias_instability
        .is_none_or(|g| same(&g.sigma_rad_s) && same(&g.tau_s))
        && m.rate_random_walk.as_ref().is_none_or(same)
        && m.quantization_rad.as_ref().is_none_or(same)
}

/// The noise of one (possibly rotated) axis for the scalar filter.
#[derive(Debug, Clone, Copy)]
struct Axis {
    /// White-noise variance per sample.
    white: f64,
    /// Gauss-Markov variance, lag factor and driving variance `s^2 (1 - phi^2)`.
    gm_var: f64,
    gm_phi: f64,
    gm_drive: f64,
    /// Random-walk increment variance per sample, `K^2 dt`.
    walk: f64,
    /// Quantization angle variance, `Q^2`.
    quant: f64,
}

impl Axis {
    fn of(m: &NoiseModel, axis: usize, dt: f64, white: f64) -> Self {
        let (gm_var, gm_phi, gm_drive) = m.bias_instability.map_or((0.0, 0.0, 0.0), |g| {
            let (s, tau) = (g.sigma_rad_s[axis], g.tau_s[axis]);
            // 1 - phi^2 through expm1: exact also where dt << tau (as the generator does).
            (
                s * s,
                (-dt / tau).exp(),
                -s * s * (-2.0 * dt / tau).exp_m1(),
            )
        });
        let k = m.rate_random_walk.map_or(0.0, |k| k[axis]);
        let q = m.quantization_rad.map_or(0.0, |q| q[axis]);
        Self {
            white,
            gm_var,
            gm_phi,
            gm_drive,
            walk: k * k * dt,
            quant: q * q,
        }
    }
}

/// `1^T Sigma^-1 1` of one axis, by the augmented Kalman filter on `x = (b, r, a, a_prev)`
/// (transition `(phi b, r, w, a)`, measurement `h = (1, 1, -1/dt, 1/dt)`), written out: the
/// transition is sparse and the update of rank one.
fn scalar_information(p: &Axis, dt: f64, samples: usize) -> Option<f64> {
    let h = [1.0, 1.0, -1.0 / dt, 1.0 / dt];
    let mut cov = [[0.0; 4]; 4];
    cov[0][0] = p.gm_var;
    cov[1][1] = p.walk;
    cov[2][2] = p.quant;
    cov[3][3] = p.quant;
    let mut x = [0.0; 4];
    let mut info = 0.0;
    for _ in 0..samples {
        let ph: [f64; 4] = std::array::from_fn(|i| (0..4).map(|j| cov[i][j] * h[j]).sum());
        let f = (0..4).map(|i| h[i] * ph[i]).sum::<f64>() + p.white;
        if f.is_nan() || f <= 0.0 {
            return None;
        }
        let e = 1.0 - (0..4).map(|i| h[i] * x[i]).sum::<f64>();
        info += e * e / f;
        for i in 0..4 {
            x[i] += ph[i] / f * e;
            for j in 0..4 {
                cov[i][j] -= ph[i] * ph[j] / f;
            }
        }
        // Predict: (b, r, a, a_prev) -> (phi b, r, fresh, a).
        let c = cov;
        let phi = p.gm_phi;
        cov = [
            [
                phi * phi * c[0][0] + p.gm_drive,
                phi * c[0][1],
                0.0,
                phi * c[0][2],
            ],
            [phi * c[1][0], c[1][1] + p.walk, 0.0, c[1][2]],
            [0.0, 0.0, p.quant, 0.0],
            [phi * c[2][0], c[2][1], 0.0, c[2][2]],
        ];
        x = [phi * x[0], x[1], 0.0, x[2]];
    }
    Some(info)
}

/// `X^T Sigma^-1 X` of the three axes together (correlated white noise with axis-dependent
/// colored processes), by the 12-state augmented Kalman filter.
fn joint_information(
    sigma: f64,
    r: &Matrix3<f64>,
    m: &NoiseModel,
    dt: f64,
    samples: usize,
) -> Option<Matrix3<f64>> {
    const S: usize = 12;
    let axes: Vec<Axis> = (0..3).map(|a| Axis::of(m, a, dt, 0.0)).collect();
    let mut h = SMatrix::<f64, 3, S>::zeros();
    let mut phi = SMatrix::<f64, S, S>::zeros();
    let mut q = SMatrix::<f64, S, S>::zeros();
    let mut cov = SMatrix::<f64, S, S>::zeros();
    for (a, p) in axes.iter().enumerate() {
        let (b, w, qa, qp) = (a, 3 + a, 6 + a, 9 + a);
        h[(a, b)] = 1.0;
        h[(a, w)] = 1.0;
        h[(a, qa)] = -1.0 / dt;
        h[(a, qp)] = 1.0 / dt;
        phi[(b, b)] = p.gm_phi;
        phi[(w, w)] = 1.0;
        phi[(qp, qa)] = 1.0;
        q[(b, b)] = p.gm_drive;
        q[(w, w)] = p.walk;
        q[(qa, qa)] = p.quant;
        cov[(b, b)] = p.gm_var;
        cov[(w, w)] = p.walk;
        cov[(qa, qa)] = p.quant;
        cov[(qp, qp)] = p.quant;
    }
    let white = r * (sigma * sigma);
    let mut x = SMatrix::<f64, S, 3>::zeros();
    let mut info = Matrix3::zeros();
    for _ in 0..samples {
        let ph = cov * h.transpose();
        let f = h * ph + white;
        let f_inv = f.cholesky()?.inverse();
        let e = Matrix3::identity() - h * x;
        info += e.transpose() * f_inv * e;
        let gain = ph * f_inv;
        x += gain * e;
        let i_kh = SMatrix::<f64, S, S>::identity() - gain * h;
        cov = i_kh * cov * i_kh.transpose() + gain * white * gain.transpose();
        x = phi * x;
        cov = phi * cov * phi.transpose() + q;
    }
    Some(info)
}

/// The bound of the scheme: the inverse Fisher information of the twelve coefficients.
#[derive(Debug, Clone)]
pub struct CramerRao {
    omega0: f64,
    /// Singular values and vectors of the scaled Fisher information (`None`: no noise, the
    /// bound is zero).
    svd: Option<(SVector<f64, PARAMS>, SMatrix<f64, PARAMS, PARAMS>)>,
}

impl CramerRao {
    /// The bound for the records of `orientations` at `site`, each carrying the information
    /// `info` about its constant drift (from [`record_information`], summed over the records of
    /// an orientation; `None`: noiseless records).
    pub fn new(site: &Site, orientations: &[Orientation], info: Option<&Matrix3<f64>>) -> Self {
        let omega0 = site.omega0();
        let Some(info) = info else {
            return Self { omega0, svd: None };
        };
        // d = Omega_0 (N n_d + C / Omega_0): the scaled design of the vector solver.
        let mut fisher = SMatrix::<f64, PARAMS, PARAMS>::zeros();
        for o in orientations {
            let n_d = o.n_d(site);
            let mut h = SMatrix::<f64, 3, PARAMS>::zeros();
            for i in 0..3 {
                for j in 0..3 {
                    h[(i, 3 * i + j)] = n_d[j] * omega0;
                }
                h[(i, 9 + i)] = omega0;
            }
            fisher += h.transpose() * info * h;
        }
        // A non-finite information (noise too large to square) identifies nothing; nalgebra's
        // SVD does not terminate on NaN.
        if fisher.iter().any(|x| !x.is_finite()) {
            return Self {
                omega0,
                svd: Some((SVector::zeros(), SMatrix::identity())),
            };
        }
        let svd = fisher.svd(false, true);
        let v = svd.v_t.expect("V requested").transpose();
        Self {
            omega0,
            svd: Some((svd.singular_values, v)),
        }
    }

    /// The gradient of quantity `q` (internal units) with respect to the scaled parameters.
    fn gradient(&self, q: Quantity) -> SVector<f64, PARAMS> {
        let mut g = SVector::<f64, PARAMS>::zeros();
        for (j, gj) in g.iter_mut().enumerate() {
            let (mut n, mut c) = (Matrix3::zeros(), Vector3::zeros());
            if j < 9 {
                n[(j / 3, j % 3)] = 1.0;
            } else {
                c[j - 9] = self.omega0;
            }
            // Every quantity is linear in the coefficients.
            *gj = GyroErrors::from_matrix(&n, &c).value(q);
        }
        g
    }

    /// The bound on the standard deviation of any unbiased estimate of `q`, internal units
    /// (rad/s for biases, rad for angles); `None` when the samples cannot identify `q` at all.
    pub fn std(&self, q: Quantity) -> Option<f64> {
        let Some((s, v)) = &self.svd else {
            return Some(0.0);
        };
        let g = self.gradient(q);
        let smax = s.max();
        let mut var = 0.0;
        for i in 0..PARAMS {
            let proj = g.dot(&v.column(i));
            if s[i] > RANK_TOLERANCE * smax {
                var += proj * proj / s[i];
            } else if proj.abs() > 1e-8 * g.norm() {
                return None;
            }
        }
        Some(var.sqrt())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::DMatrix;

    use crate::model::experiment::tests::colored;
    use crate::model::noise::GaussMarkov;
    use crate::model::prediction::covariance::tests::dense_covariance;
    use crate::model::turntable::standard_orientations;

    /// White, correlated white, each colored process, all together (isotropic), and correlated
    /// white with axis-dependent colored processes (the joint filter).
    fn models() -> Vec<NoiseModel> {
        let all = colored();
        let gm = GaussMarkov {
            sigma_rad_s: [1e-7, 2e-7, 3e-7],
            tau_s: [0.5, 2.0, 30.0],
        };
        vec![
            NoiseModel::white(),
            NoiseModel {
                white_cholesky: all.white_cholesky,
                ..NoiseModel::white()
            },
            NoiseModel {
                bias_instability: Some(gm),
                ..NoiseModel::white()
            },
            NoiseModel {
                rate_random_walk: all.rate_random_walk,
                ..NoiseModel::white()
            },
            NoiseModel {
                quantization_rad: all.quantization_rad,
                ..NoiseModel::white()
            },
            all,
            NoiseModel {
                bias_instability: Some(gm),
                rate_random_walk: Some([1e-9, 0.0, 3e-9]),
                ..all
            },
        ]
    }

    /// `X^T Sigma^-1 X` of a record, `X = (I, ..., I)^T`, by a dense Cholesky solve.
    fn dense_information(sigma: f64, m: &NoiseModel, dt: f64, n: usize) -> Matrix3<f64> {
        let chol = dense_covariance(sigma, m, dt, n).cholesky().unwrap();
        let x = DMatrix::from_fn(3 * n, 3, |p, c| f64::from(u8::from(p % 3 == c)));
        let s = x.transpose() * chol.solve(&x);
        Matrix3::from_fn(|r, c| s[(r, c)])
    }

    #[test]
    fn record_information_is_the_dense_generalised_least_squares_information() {
        let (n, dt, sigma) = (120, 0.1, 1e-7);
        for m in models() {
            let exact = dense_information(sigma, &m, dt, n);
            let got = record_information(sigma, &m, dt, n).unwrap();
            let scale = exact.abs().max();
            assert!(
                (got - exact).abs().max() <= 1e-10 * scale,
                "{m:?}:\n{got}\nvs\n{exact}"
            );
        }
        assert_eq!(record_information(0.0, &NoiseModel::white(), dt, n), None);
    }

    #[test]
    fn the_bound_is_the_covariance_of_the_generalised_least_squares_estimate() {
        // The stacked model of the scheme, dense: every sample of every orientation,
        // y = N omega_k + C + n, theta = (N row by row, C) unscaled.
        let (n, dt, sigma) = (60, 0.1, 1e-7);
        for lat in [58.0, 45.0, 10.0] {
            let site = crate::model::site::test_site(lat);
            let set = standard_orientations();
            for m in [NoiseModel::white(), colored()] {
                let chol = dense_covariance(sigma, &m, dt, n).cholesky().unwrap();
                let mut fisher = DMatrix::<f64>::zeros(12, 12);
                for o in &set {
                    let w = o.earth_rate_body(&site);
                    let x = DMatrix::from_fn(3 * n, 12, |p, j| {
                        let axis = p % 3;
                        match j {
                            0..=8 if j / 3 == axis => w[j % 3],
                            9..=11 if j - 9 == axis => 1.0,
                            _ => 0.0,
                        }
                    });
                    fisher += x.transpose() * chol.solve(&x);
                }
                let cov = fisher.try_inverse().unwrap();
                let info = record_information(sigma, &m, dt, n).unwrap();
                let bound = CramerRao::new(&site, &set, Some(&info));
                for q in Quantity::GYRO {
                    let g = DMatrix::from_fn(12, 1, |j, _| {
                        let (mut nn, mut c) = (Matrix3::zeros(), Vector3::zeros());
                        if j < 9 {
                            nn[(j / 3, j % 3)] = 1.0;
                        } else {
                            c[j - 9] = 1.0;
                        }
                        GyroErrors::from_matrix(&nn, &c).value(q)
                    });
                    let exact = (g.transpose() * &cov * &g)[0].sqrt();
                    let got = bound.std(q).unwrap();
                    assert!(
                        ((got - exact) / exact).abs() < 1e-10,
                        "lat {lat}, {m:?}, {}: {got:e} vs {exact:e}",
                        q.name()
                    );
                }
            }
        }
    }
}
