//! A linear, discrete-time Kalman filter: the estimator of the systematic-calibration method
//! (issue 17), kept apart from the SINS error model that feeds it.
//!
//! # Model
//! `x_k = Phi_k x_(k-1) + w_k`, `w_k ~ N(0, Q_k)`; `z_k = H_k x_k + v_k`, `v_k ~ N(0, R_k)`.
//!
//! # Method: an array square-root filter
//! The filter carries a lower-triangular factor `L` of the covariance, `P = L L^T`, never `P`
//! itself, and updates it by orthogonal transformations (QR), so `P` stays symmetric and
//! positive semi-definite by construction and the arithmetic works on numbers of the size of
//! standard deviations, not variances: half the dynamic range (Kaminski, Bryson and Schmidt,
//! *Discrete square root filtering: a survey of current techniques*, IEEE TAC 16, 1971;
//! Grewal and Andrews, *Kalman Filtering: Theory and Practice*, ch. 6).
//! * Predict, with `Q = G G^T`: `x <- Phi x`; the rows of `[Phi L, G]^T` are triangularised,
//!   `[Phi L, G]^T = Q_r R`, and `L <- R^T` (since `Phi P Phi^T + Q = R^T R`).
//! * Update, with `R = L_R L_R^T` (Cholesky; a non-positive-definite `R` is refused): the
//!   pre-array `[[L_R, H L], [0, L]]` is triangularised the same way into
//!   `[[S^(1/2), 0], [K_s, L+]]`, where `S^(1/2)` factors the innovation covariance
//!   `H P H^T + R`, the gain is `K = K_s S^(-1/2)` and `L+` is the posterior factor;
//!   `x <- x + K (z - H x)`.
//!
//! Unlike the conventional `(I - K H) P` and even Joseph's form, which lose definiteness (or
//! all accuracy) when a measurement is far more precise than the prior along nearly parallel
//! directions, as zero-velocity updates of a calibration are, the square-root form keeps the
//! covariance accurate there (the test with the exact rational answer shows it).
//!
//! The filter holds no time, no units and no notion of which state is which: the caller builds
//! `Phi`, `G`, `H`, `R`.

use nalgebra::{DMatrix, DVector};

/// Why a filter step was refused.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum KalmanError {
    /// A matrix or vector of the wrong size.
    #[error("Kalman filter: `{what}` is {got_rows} x {got_cols}, expected {rows} x {cols}")]
    Dimension {
        /// The argument.
        what: &'static str,
        /// Its rows.
        got_rows: usize,
        /// Its columns.
        got_cols: usize,
        /// The rows expected.
        rows: usize,
        /// The columns expected.
        cols: usize,
    },
    /// An argument holds a NaN or an infinity.
    #[error("Kalman filter: `{what}` is not finite")]
    NonFinite {
        /// The argument.
        what: &'static str,
    },
    /// A covariance that must be positive definite is not.
    #[error("Kalman filter: `{what}` is not a positive-definite covariance")]
    NotPositiveDefinite {
        /// The argument.
        what: &'static str,
    },
}

/// The filter's state estimate and the factor of its covariance.
#[derive(Debug, Clone, PartialEq)]
pub struct KalmanFilter {
    x: DVector<f64>,
    /// Lower triangular, `P = l l^T`.
    l: DMatrix<f64>,
}

fn expect(
    what: &'static str,
    (got_rows, got_cols): (usize, usize),
    (rows, cols): (usize, usize),
) -> Result<(), KalmanError> {
    if (got_rows, got_cols) == (rows, cols) {
        Ok(())
    } else {
        Err(KalmanError::Dimension {
            what,
            got_rows,
            got_cols,
            rows,
            cols,
        })
    }
}

fn finite(what: &'static str, values: &[f64]) -> Result<(), KalmanError> {
    if values.iter().all(|v| v.is_finite()) {
        Ok(())
    } else {
        Err(KalmanError::NonFinite { what })
    }
}

/// The lower Cholesky factor of the covariance `c`, or the error naming it.
fn cholesky(what: &'static str, c: &DMatrix<f64>) -> Result<DMatrix<f64>, KalmanError> {
    let sym = (c + c.transpose()) * 0.5;
    sym.cholesky()
        .map(|ch| ch.l())
        .ok_or(KalmanError::NotPositiveDefinite { what })
}

/// The lower-triangular `T` with `T T^T = A A^T`, from the QR factorisation of `A^T`.
fn triangularised(a: &DMatrix<f64>) -> DMatrix<f64> {
    a.transpose().qr().r().transpose()
}

impl KalmanFilter {
    /// A filter with the prior estimate `x0` and its covariance `p0` (n x n, positive definite).
    pub fn new(x0: DVector<f64>, p0: &DMatrix<f64>) -> Result<Self, KalmanError> {
        let n = x0.len();
        expect("P0", p0.shape(), (n, n))?;
        finite("x0", x0.as_slice())?;
        finite("P0", p0.as_slice())?;
        let l = cholesky("P0", p0)?;
        Ok(Self { x: x0, l })
    }

    /// The number of states.
    pub fn len(&self) -> usize {
        self.x.len()
    }

    /// Whether the filter has no states.
    pub fn is_empty(&self) -> bool {
        self.x.is_empty()
    }

    /// The state estimate.
    pub fn state(&self) -> &DVector<f64> {
        &self.x
    }

    /// The covariance of the estimate's error, `L L^T`.
    pub fn covariance(&self) -> DMatrix<f64> {
        &self.l * self.l.transpose()
    }

    /// The standard deviation of state `i`'s error (the norm of row `i` of `L`).
    pub fn std_dev(&self, i: usize) -> f64 {
        self.l.row(i).norm()
    }

    /// Sets the estimate of state `i` (after feeding it back into the system it describes, as a
    /// closed-loop calibration does), leaving the covariance as it is.
    pub fn set_state(&mut self, i: usize, value: f64) {
        self.x[i] = value;
    }

    /// The time update with the transition `phi` (n x n) and a factor `g` (n x p) of the
    /// process-noise covariance, `Q = G G^T` (a diagonal `Q` gives `G = diag(sqrt(q))`).
    pub fn predict(&mut self, phi: &DMatrix<f64>, g: &DMatrix<f64>) -> Result<(), KalmanError> {
        let n = self.len();
        expect("Phi", phi.shape(), (n, n))?;
        expect("G", (g.nrows(), n), (n, n))?;
        finite("Phi", phi.as_slice())?;
        finite("G", g.as_slice())?;
        let mut pre = DMatrix::zeros(n, n + g.ncols());
        pre.columns_mut(0, n).copy_from(&(phi * &self.l));
        pre.columns_mut(n, g.ncols()).copy_from(g);
        self.x = phi * &self.x;
        self.l = triangularised(&pre);
        Ok(())
    }

    /// The measurement update with the measurement `z = H x + v`, `v ~ N(0, r)` (`r` positive
    /// definite); returns the innovation `z - H x` (before the update) and its covariance
    /// `H P H^T + R`, for consistency checks.
    pub fn update(
        &mut self,
        z: &DVector<f64>,
        h: &DMatrix<f64>,
        r: &DMatrix<f64>,
    ) -> Result<(DVector<f64>, DMatrix<f64>), KalmanError> {
        let (n, m) = (self.len(), z.len());
        expect("H", h.shape(), (m, n))?;
        expect("R", r.shape(), (m, m))?;
        finite("z", z.as_slice())?;
        finite("H", h.as_slice())?;
        finite("R", r.as_slice())?;
        let l_r = cholesky("R", r)?;
        let mut pre = DMatrix::zeros(m + n, m + n);
        pre.view_mut((0, 0), (m, m)).copy_from(&l_r);
        pre.view_mut((0, m), (m, n)).copy_from(&(h * &self.l));
        pre.view_mut((m, m), (n, n)).copy_from(&self.l);
        let post = triangularised(&pre);
        let s_half = post.view((0, 0), (m, m)).into_owned();
        let k_s = post.view((m, 0), (n, m)).into_owned();
        let innovation = z - h * &self.x;
        // K y = K_s S^(-1/2) y: one triangular solve, no inverse.
        let whitened =
            s_half
                .solve_lower_triangular(&innovation)
                .ok_or(KalmanError::NotPositiveDefinite {
                    what: "H P H^T + R",
                })?;
        self.x += k_s * whitened;
        self.l = post.view((m, m), (n, n)).into_owned();
        Ok((innovation, &s_half * s_half.transpose()))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;
    use rand_distr::{Distribution, StandardNormal};
    use rand_xoshiro::Xoshiro256PlusPlus;

    fn normal(rng: &mut Xoshiro256PlusPlus) -> f64 {
        StandardNormal.sample(rng)
    }

    fn relative(a: &DMatrix<f64>, b: &DMatrix<f64>) -> f64 {
        (a - b).abs().max() / b.abs().max()
    }

    fn scalar(x: f64) -> DMatrix<f64> {
        DMatrix::from_element(1, 1, x)
    }

    #[test]
    fn a_constant_state_gets_the_batch_least_squares_estimate() {
        // With Phi = I and Q = 0 the filter's posterior is the generalised least-squares
        // solution of the prior and all measurements together (information form):
        // P = (P0^-1 + sum H^T R^-1 H)^-1, x = P (P0^-1 x0 + sum H^T R^-1 z).
        let mut rng = Xoshiro256PlusPlus::seed_from_u64(17);
        let n = 4;
        let truth = DVector::from_fn(n, |i, _| i as f64 - 1.5);
        let x0 = DVector::zeros(n);
        let p0 = DMatrix::from_diagonal_element(n, n, 100.0);
        let mut kf = KalmanFilter::new(x0.clone(), &p0).unwrap();
        let mut info = p0.clone().try_inverse().unwrap();
        let mut info_x = &info * &x0;
        let (id, no_noise) = (DMatrix::identity(n, n), DMatrix::zeros(n, 1));
        for k in 0..30 {
            let m = 1 + k % 3;
            let h = DMatrix::from_fn(m, n, |_, _| normal(&mut rng));
            let sd = DVector::from_fn(m, |i, _| 0.01 * (1.0 + i as f64));
            let r = DMatrix::from_diagonal(&sd.map(|s| s * s));
            let z = &h * &truth + DVector::from_fn(m, |i, _| sd[i] * normal(&mut rng));
            kf.predict(&id, &no_noise).unwrap();
            let (innovation, s) = kf.update(&z, &h, &r).unwrap();
            assert_eq!((innovation.len(), s.shape()), (m, (m, m)));
            let r_inv = r.try_inverse().unwrap();
            info += h.transpose() * &r_inv * &h;
            info_x += h.transpose() * &r_inv * &z;
        }
        let p = info.try_inverse().unwrap();
        let x = &p * info_x;
        let dp = relative(&kf.covariance(), &p);
        assert!(dp < 1e-10, "{dp}");
        let dx = (kf.state() - &x).abs().max() / x.abs().max();
        assert!(dx < 1e-10, "{dx}");
        for i in 0..n {
            assert!((kf.std_dev(i) - p[(i, i)].sqrt()).abs() < 1e-10 * p[(i, i)].sqrt());
            assert!((kf.state()[i] - truth[i]).abs() < 5.0 * kf.std_dev(i));
        }
    }

    #[test]
    fn a_random_walk_reaches_the_steady_state_of_the_riccati_equation() {
        // x_k = x_(k-1) + w, z = x + v: the prior variance converges to
        // M = (Q + sqrt(Q^2 + 4 Q R)) / 2 and the posterior to M R / (M + R).
        let (q, r) = (0.3f64, 2.0);
        let mut kf = KalmanFilter::new(DVector::zeros(1), &scalar(50.0)).unwrap();
        let one = scalar(1.0);
        for _ in 0..200 {
            kf.predict(&one, &scalar(q.sqrt())).unwrap();
            kf.update(&DVector::zeros(1), &one, &scalar(r)).unwrap();
        }
        let m = (q + (q * q + 4.0 * q * r).sqrt()) / 2.0;
        let expected = m * r / (m + r);
        let got = kf.covariance()[(0, 0)];
        assert!((got - expected).abs() < 1e-14, "{got} {expected}");
    }

    #[test]
    fn precise_measurements_along_nearly_parallel_directions_keep_the_exact_covariance() {
        // The classic failure of the conventional update (Kaminski et al. 1971): P0 = I and two
        // measurements h1 = (1, 1, 1), h2 = (1, 1, 1 + d) with R = d^2, d = 1e-9 (d^2 is below
        // the machine epsilon relative to 1). The exact posterior, computed in rational
        // arithmetic as (I + (h1 h1^T + h2 h2^T) / d^2)^-1, is below (to 1e-10); its eigenvalues
        // are about 0, 0.75 and 1. The conventional (I - K H) P gives 0.998 for the second, and
        // Joseph's form a negative first eigenvalue; the square-root form agrees to the 1e-7
        // that representing 1 + d in binary allows.
        let exact = DMatrix::from_row_slice(
            3,
            3,
            &[
                0.625, -0.375, -0.25, //
                -0.375, 0.625, -0.25, //
                -0.25, -0.25, 0.5,
            ],
        );
        let d = 1e-9;
        let mut kf = KalmanFilter::new(DVector::zeros(3), &DMatrix::identity(3, 3)).unwrap();
        for h in [[1.0, 1.0, 1.0], [1.0, 1.0, 1.0 + d]] {
            let h = DMatrix::from_row_slice(1, 3, &h);
            kf.update(&DVector::zeros(1), &h, &scalar(d * d)).unwrap();
        }
        let p = kf.covariance();
        assert!((&p - &exact).abs().max() < 1e-6, "{p}");
        let eig = p.clone().symmetric_eigen().eigenvalues;
        assert!(eig.iter().all(|&e| e > -1e-15), "{eig}");
        assert_eq!(p, p.transpose());
    }

    #[test]
    fn process_noise_and_transition_propagate_the_covariance() {
        // Phi P Phi^T + G G^T against the direct product, for a full Phi and a 3 x 2 G.
        let p0 = DMatrix::from_row_slice(3, 3, &[4.0, 1.0, 0.5, 1.0, 3.0, -0.2, 0.5, -0.2, 2.0]);
        let phi = DMatrix::from_row_slice(3, 3, &[1.0, 0.1, 0.0, 0.0, 1.0, 0.1, 0.2, 0.0, 0.9]);
        let g = DMatrix::from_row_slice(3, 2, &[0.1, 0.0, 0.0, 0.3, 0.05, 0.02]);
        let mut kf = KalmanFilter::new(DVector::from_element(3, 1.0), &p0).unwrap();
        kf.predict(&phi, &g).unwrap();
        let expected = &phi * &p0 * phi.transpose() + &g * g.transpose();
        assert!(relative(&kf.covariance(), &expected) < 1e-14);
        assert_eq!(kf.state(), &(&phi * DVector::from_element(3, 1.0)));
    }

    #[test]
    fn bad_arguments_are_refused_not_propagated() {
        let mut kf = KalmanFilter::new(DVector::zeros(2), &DMatrix::identity(2, 2)).unwrap();
        let e = kf
            .predict(&DMatrix::identity(3, 3), &DMatrix::zeros(2, 2))
            .unwrap_err();
        assert_eq!(
            e.to_string(),
            "Kalman filter: `Phi` is 3 x 3, expected 2 x 2"
        );
        let mut g = DMatrix::zeros(2, 2);
        g[(0, 0)] = f64::NAN;
        assert_eq!(
            kf.predict(&DMatrix::identity(2, 2), &g).unwrap_err(),
            KalmanError::NonFinite { what: "G" }
        );
        let h = DMatrix::from_row_slice(1, 2, &[1.0, 0.0]);
        let e = kf
            .update(&DVector::zeros(1), &h, &scalar(-1.0))
            .unwrap_err();
        assert_eq!(
            e.to_string(),
            "Kalman filter: `R` is not a positive-definite covariance"
        );
        assert_eq!(
            KalmanFilter::new(DVector::zeros(2), &DMatrix::identity(3, 3))
                .unwrap_err()
                .to_string(),
            "Kalman filter: `P0` is 3 x 3, expected 2 x 2"
        );
        // Nothing changed by the refused steps.
        assert_eq!(kf.covariance(), DMatrix::identity(2, 2));
        assert_eq!(kf.state(), &DVector::zeros(2));
    }
}
