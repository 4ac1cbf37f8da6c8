//! Polynomial approximation of a record and its analytic derivative (module A of fig. 1).
//!
//! Method: least squares in the Chebyshev basis `T_0..T_p` on normalised time
//! `tau = 2 t / T - 1` in `[-1, 1]`, over the samples `t_i = i T / N`, `i = 0..N`. The Householder
//! QR factorisation `Phi = Q R` of the design matrix is computed once per time grid; each fit
//! then solves the seminormal equations `R^T R c = Phi^T y`. Because the discrete Chebyshev basis
//! is nearly orthogonal on a uniform grid (`cond(Phi)` is about 2 at degree 12), this reaches
//! the accuracy of a full QR solve (checked by a test) while needing only `Phi^T y`, which is
//! accumulated by the three-term recurrence without storing `Phi` or `Q`. Raw powers of `t` and
//! their normal equations would be hopelessly ill-conditioned at degree 12.
//!
//! Derivative: `d/dt T_m(tau) = (2/T) T_m'(tau)`; the model-fit step only needs the *mean* of the
//! polynomial and of its derivative over the sample points, which are linear in the coefficients
//! and precomputed here ([`ChebyshevFit::mean_value_weights`], [`ChebyshevFit::mean_derivative_weights`]).

use std::sync::Arc;

use nalgebra::{DMatrix, DVector};

use crate::model::lanes::{Lanes, MAX_LANES};

/// Why a polynomial fit cannot be set up.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum FitError {
    /// Fewer samples than coefficients.
    #[error("polynomial degree {degree} needs at least {} samples, the record has {samples}", degree + 1)]
    TooFewSamples {
        /// The polynomial degree.
        degree: usize,
        /// The samples of the record.
        samples: usize,
    },
    /// The least-squares problem is rank-deficient in floating point.
    #[error("the design matrix of degree {degree} is numerically singular")]
    Singular {
        /// The polynomial degree.
        degree: usize,
    },
}

/// A least-squares Chebyshev fit on a fixed uniform time grid.
#[derive(Debug, Clone)]
pub struct ChebyshevFit {
    samples: usize,
    degree: usize,
    /// Upper-triangular factor of the design matrix, `(p+1) x (p+1)`.
    r: DMatrix<f64>,
    mean_value: Vec<f64>,
    mean_derivative: Vec<f64>,
    /// Per-sample weights of the functionals "mean of the fitted polynomial" and "mean of its
    /// derivative": `sum_i w_i y_i` equals the mean taken from the fitted coefficients.
    value_weights: Vec<f64>,
    derivative_weights: Vec<f64>,
}

/// The fitted polynomials of a record with `C` channels.
#[derive(Debug, Clone, PartialEq)]
pub struct Fitted<const C: usize> {
    /// `coefficients[m][j]`: coefficient of `T_m` for channel `j`.
    pub coefficients: Vec<[f64; C]>,
    /// Root mean square of the residual of each channel, in the channel's unit.
    pub residual_rms: [f64; C],
}

/// `T_0(tau) .. T_p(tau)` into `out`.
#[inline(always)]
fn chebyshev(tau: f64, out: &mut [f64]) {
    out[0] = 1.0;
    if out.len() > 1 {
        out[1] = tau;
    }
    for m in 2..out.len() {
        out[m] = 2.0 * tau * out[m - 1] - out[m - 2];
    }
}

/// Calls `f(m, T_m(tau))` for `m = 0..cols` in order, every column from the two before by the
/// recurrence of [`chebyshev`] (the same operations on each sample, so the same numbers).
fn for_each_chebyshev_column(tau: &[f64], cols: usize, mut f: impl FnMut(usize, &[f64])) {
    let (mut older, mut old) = (vec![1.0; tau.len()], tau.to_vec());
    f(0, &older);
    if cols > 1 {
        f(1, &old);
    }
    let mut new = vec![0.0; tau.len()];
    for m in 2..cols {
        for (((x, &t), &a), &b) in new.iter_mut().zip(tau).zip(&old).zip(&older) {
            *x = 2.0 * t * a - b;
        }
        f(m, &new);
        // older <- T_{m-1}, old <- T_m; the oldest column becomes the next one's buffer.
        std::mem::swap(&mut older, &mut old);
        std::mem::swap(&mut old, &mut new);
    }
}

/// `sum_i d/dtau T_m(tau_i)` for every column `m` of the design `phi` (`T_m(tau_i)` in row `i`),
/// by the recurrence `T_m' = 2 m T_{m-1} + (m/(m-2)) T_{m-2}'` (`T_0' = 0`, `T_1' = 1`,
/// `T_2' = 4 tau`), each column's sum taken over the samples in order.
fn mean_derivatives(phi: &DMatrix<f64>, tau: &[f64]) -> Vec<f64> {
    let cols = phi.ncols();
    let mut sums = vec![0.0; cols];
    let (mut older, mut old) = (vec![0.0; tau.len()], vec![0.0; tau.len()]);
    for (m, sum) in sums.iter_mut().enumerate().skip(1) {
        let mut dt = std::mem::take(&mut older);
        if m == 1 {
            dt.fill(1.0);
        } else if m == 2 {
            for (d, &t) in dt.iter_mut().zip(tau) {
                *d = 4.0 * t;
            }
        } else {
            let (two_m, ratio) = (2.0 * m as f64, m as f64 / (m as f64 - 2.0));
            // dt still holds T_{m-2}': `older` before the take.
            for (d, &t) in dt.iter_mut().zip(phi.column(m - 1).iter()) {
                *d = two_m * t + ratio * *d;
            }
        }
        for &d in &dt {
            *sum += d;
        }
        older = std::mem::replace(&mut old, dt);
    }
    sums
}

/// The fits already set up, by their time grid (samples, degree, duration): the experiments of
/// a sweep's grid points that share their timing share their fits (setting up a fit of 60 001
/// samples is a QR factorisation of milliseconds; a sweep over sigma has many points of one
/// timing). A fit is a pure function of its grid, so a shared one is the one a fresh set-up gives.
#[derive(Debug, Default, Clone)]
pub struct Fits {
    made: Vec<((usize, usize, u64), Arc<ChebyshevFit>)>,
}

impl Fits {
    /// [`ChebyshevFit::new`] of this grid, set up once.
    pub fn get(
        &mut self,
        samples: usize,
        degree: usize,
        duration_s: f64,
    ) -> Result<Arc<ChebyshevFit>, FitError> {
        let key = (samples, degree, duration_s.to_bits());
        if let Some((_, fit)) = self.made.iter().find(|(k, _)| *k == key) {
            return Ok(Arc::clone(fit));
        }
        let fit = Arc::new(ChebyshevFit::new(samples, degree, duration_s)?);
        self.made.push((key, Arc::clone(&fit)));
        Ok(fit)
    }

    /// The number of fits set up.
    pub fn len(&self) -> usize {
        self.made.len()
    }

    /// Whether no fit is set up yet.
    pub fn is_empty(&self) -> bool {
        self.made.is_empty()
    }
}

impl ChebyshevFit {
    /// The fit of degree `degree` over `samples` equally spaced samples spanning `duration_s`.
    ///
    /// The design, the derivatives of its columns and the per-sample weights are computed a
    /// column at a time (`for_each_chebyshev_column`): the matrix's own (column-major) order,
    /// each column from the two before by the recurrence of `chebyshev`, so that every number
    /// is the one the row-by-row formulation gives (tested) at a fraction of its cost (the
    /// set-up of a fit of 60 001 samples runs before any unit can start).
    pub fn new(samples: usize, degree: usize, duration_s: f64) -> Result<Self, FitError> {
        if samples < degree + 1 || samples < 2 {
            return Err(FitError::TooFewSamples { degree, samples });
        }
        let cols = degree + 1;
        let tau: Vec<f64> = (0..samples).map(|i| Self::tau(i, samples)).collect();
        let mut phi = DMatrix::zeros(samples, cols);
        for_each_chebyshev_column(&tau, cols, |m, t| {
            phi.column_mut(m).copy_from_slice(t);
        });
        let n = samples as f64;
        let mean_value: Vec<f64> = (0..cols).map(|m| phi.column(m).sum() / n).collect();
        // Derivatives in tau, then d tau/dt = 2/T; and the mean over the samples.
        let mut mean_derivative = mean_derivatives(&phi, &tau);
        for x in &mut mean_derivative {
            *x *= 2.0 / duration_s / n;
        }
        // The design is factorised in place: only R is kept.
        let r = phi.qr().r();
        let diag_min = r
            .diagonal()
            .iter()
            .fold(f64::INFINITY, |a, &b| a.min(b.abs()));
        let diag_max = r.diagonal().iter().fold(0.0f64, |a, &b| a.max(b.abs()));
        if diag_min.is_nan() || diag_min <= 1e-10 * diag_max {
            return Err(FitError::Singular { degree });
        }
        // mu^T c = mu^T (R^T R)^-1 Phi^T y = sum_i (Phi_i . g) y_i with R^T R g = mu.
        let solve = |mu: &[f64]| -> Vec<f64> {
            let b: Vec<[f64; 1]> = mu.iter().map(|&x| [x]).collect();
            seminormal_solve(&r, b).into_iter().map(|[x]| x).collect()
        };
        let (g_value, g_derivative) = (solve(&mean_value), solve(&mean_derivative));
        // Phi_i . g summed over m in order from -0.0, as `Iterator::sum` of the products does.
        let mut value_weights = vec![-0.0; samples];
        let mut derivative_weights = vec![-0.0; samples];
        for_each_chebyshev_column(&tau, cols, |m, t| {
            let (gv, gd) = (g_value[m], g_derivative[m]);
            for ((wv, wd), &t) in value_weights.iter_mut().zip(&mut derivative_weights).zip(t) {
                *wv += t * gv;
                *wd += t * gd;
            }
        });
        Ok(Self {
            samples,
            degree,
            r,
            mean_value,
            mean_derivative,
            value_weights,
            derivative_weights,
        })
    }

    #[inline(always)]
    fn tau(i: usize, samples: usize) -> f64 {
        2.0 * i as f64 / (samples - 1) as f64 - 1.0
    }

    /// Per-sample weights `w_i`: `sum_i w_i y_i` is the mean over the samples of the polynomial
    /// fitted to `y`, without fitting it.
    pub fn sample_value_weights(&self) -> &[f64] {
        &self.value_weights
    }

    /// Per-sample weights `w_i`: `sum_i w_i y_i` is the mean over the samples of the derivative
    /// (1/s) of the polynomial fitted to `y`.
    pub fn sample_derivative_weights(&self) -> &[f64] {
        &self.derivative_weights
    }

    /// Number of samples of the grid.
    pub fn samples(&self) -> usize {
        self.samples
    }

    /// Polynomial degree.
    pub fn degree(&self) -> usize {
        self.degree
    }

    /// `mean_i T_m(tau_i)`: the mean of the polynomial over the samples is `sum_m c_m w_m`.
    pub fn mean_value_weights(&self) -> &[f64] {
        &self.mean_value
    }

    /// `mean_i d/dt T_m(tau(t_i))`, 1/s: the mean of the derivative is `sum_m c_m w_m`.
    pub fn mean_derivative_weights(&self) -> &[f64] {
        &self.mean_derivative
    }

    /// Fit every channel of `record` (one row per sample) and measure the residuals.
    ///
    /// # Panics
    /// If `record.len()` differs from the grid's number of samples (a programming error).
    pub fn fit<const C: usize>(&self, record: &[[f64; C]]) -> Fitted<C> {
        assert_eq!(
            record.len(),
            self.samples,
            "record length differs from the fit grid"
        );
        let cols = self.degree + 1;
        let mut t = vec![0.0; cols];
        // Phi^T y, accumulated by rows.
        let mut b = vec![[0.0; C]; cols];
        for (i, y) in record.iter().enumerate() {
            chebyshev(Self::tau(i, self.samples), &mut t);
            for (bm, &tm) in b.iter_mut().zip(&t) {
                for j in 0..C {
                    bm[j] += tm * y[j];
                }
            }
        }
        let c = seminormal_solve(&self.r, b);
        // Residuals, second pass.
        let mut sq = [0.0; C];
        for (i, y) in record.iter().enumerate() {
            chebyshev(Self::tau(i, self.samples), &mut t);
            let mut fit = [0.0; C];
            for (cm, &tm) in c.iter().zip(&t) {
                for j in 0..C {
                    fit[j] += tm * cm[j];
                }
            }
            for j in 0..C {
                let e = y[j] - fit[j];
                sq[j] += e * e;
            }
        }
        let n = self.samples as f64;
        Fitted {
            coefficients: c,
            residual_rms: sq.map(|s| (s / n).sqrt()),
        }
    }

    /// The residual RMS of [`Self::fit`] for `V::N` records at once, in vector lanes: the same
    /// bits, lane by lane, as `fit(record_l).residual_rms` (the same operations in the same
    /// order; the Chebyshev recurrence and the seminormal solves stay scalar). `samples` holds
    /// channel `j` of sample `k` of record `l` at `(k * C + j) * V::N + l`.
    ///
    /// `#[inline(always)]`: it runs inside the batch kernels, compiled for their instruction set
    /// ([`crate::model::lanes`]); no closures do lane arithmetic here for the same reason.
    ///
    /// # Panics
    /// If `samples` does not hold the grid's number of samples.
    #[inline(always)]
    pub fn residual_rms_lanes<V: Lanes, const C: usize>(&self, samples: &[f64]) -> Vec<[f64; C]> {
        let row = C * V::N;
        assert_eq!(
            samples.len(),
            self.samples * row,
            "record length differs from the fit grid"
        );
        let cols = self.degree + 1;
        let zero = [V::splat(0.0); C];
        let mut t = vec![0.0; cols];
        // Phi^T y, accumulated by rows, as in `fit`.
        let mut b = vec![zero; cols];
        for (i, y) in samples.chunks_exact(row).enumerate() {
            chebyshev(Self::tau(i, self.samples), &mut t);
            let y = load_lanes::<V, C>(y);
            for (bm, &tm) in b.iter_mut().zip(&t) {
                let tm = V::splat(tm);
                for j in 0..C {
                    bm[j] = bm[j] + tm * y[j];
                }
            }
        }
        let b: Vec<[V::Array; C]> = b.iter().map(|bm| bm.map(V::to_array)).collect();
        let mut c = vec![[[0.0; C]; MAX_LANES]; cols];
        for l in 0..V::N {
            let bl: Vec<[f64; C]> = b
                .iter()
                .map(|bm| std::array::from_fn(|j| bm[j].as_ref()[l]))
                .collect();
            for (cm, x) in c.iter_mut().zip(seminormal_solve(&self.r, bl)) {
                cm[l] = x;
            }
        }
        let mut cv = vec![zero; cols];
        for (cv, c) in cv.iter_mut().zip(&c) {
            for (j, v) in cv.iter_mut().enumerate() {
                *v = V::from_fn(|l| c[l][j]);
            }
        }
        // Residuals, second pass.
        let mut sq = zero;
        for (i, y) in samples.chunks_exact(row).enumerate() {
            chebyshev(Self::tau(i, self.samples), &mut t);
            let y = load_lanes::<V, C>(y);
            let mut fit = zero;
            for (cm, &tm) in cv.iter().zip(&t) {
                let tm = V::splat(tm);
                for j in 0..C {
                    fit[j] = fit[j] + tm * cm[j];
                }
            }
            for j in 0..C {
                let e = y[j] - fit[j];
                sq[j] = sq[j] + e * e;
            }
        }
        let n = self.samples as f64;
        let sq = sq.map(V::to_array);
        (0..V::N)
            .map(|l| std::array::from_fn(|j| (sq[j].as_ref()[l] / n).sqrt()))
            .collect()
    }

    /// The design matrix, for tests.
    #[cfg(test)]
    fn design(&self) -> DMatrix<f64> {
        let mut phi = DMatrix::zeros(self.samples, self.degree + 1);
        let mut row = vec![0.0; self.degree + 1];
        for i in 0..self.samples {
            chebyshev(Self::tau(i, self.samples), &mut row);
            for m in 0..=self.degree {
                phi[(i, m)] = row[m];
            }
        }
        phi
    }
}

/// `C` lanes of `V` from `y`: lane `l` of channel `j` at `y[j * V::N + l]`.
#[inline(always)]
fn load_lanes<V: Lanes, const C: usize>(y: &[f64]) -> [V; C] {
    let mut v = [V::splat(0.0); C];
    for (j, v) in v.iter_mut().enumerate() {
        *v = V::load(&y[j * V::N..]);
    }
    v
}

/// Solve `R^T R c = b` for upper-triangular `R` (forward, then back substitution), for `C`
/// right-hand sides at once.
fn seminormal_solve<const C: usize>(r: &DMatrix<f64>, b: Vec<[f64; C]>) -> Vec<[f64; C]> {
    let n = b.len();
    let mut z = b;
    for m in 0..n {
        for k in 0..m {
            let (rkm, zk) = (r[(k, m)], z[k]);
            for j in 0..C {
                z[m][j] -= rkm * zk[j];
            }
        }
        let rmm = r[(m, m)];
        for v in &mut z[m] {
            *v /= rmm;
        }
    }
    for m in (0..n).rev() {
        for k in m + 1..n {
            let (rmk, zk) = (r[(m, k)], z[k]);
            for j in 0..C {
                z[m][j] -= rmk * zk[j];
            }
        }
        let rmm = r[(m, m)];
        for v in &mut z[m] {
            *v /= rmm;
        }
    }
    z
}

/// A small dense least-squares design `a = Q R` (Householder), factorised once for any number of
/// right-hand sides: the calibration solvers keep theirs for every pass.
#[derive(Debug, Clone)]
pub struct LeastSquaresQr {
    q_t: DMatrix<f64>,
    r: DMatrix<f64>,
}

impl LeastSquaresQr {
    /// The factors of `a`.
    pub fn new(a: &DMatrix<f64>) -> Self {
        let qr = a.clone().qr();
        Self {
            q_t: qr.q().transpose(),
            r: qr.r(),
        }
    }

    /// The least-squares solution `R^-1 Q^T y` (`None` where `R` is singular).
    pub fn solve(&self, y: &DVector<f64>) -> Option<DVector<f64>> {
        let qty = &self.q_t * y;
        self.r.solve_upper_triangular(&qty)
    }
}

/// Solve a small dense least-squares problem by Householder QR.
pub fn least_squares_qr(a: &DMatrix<f64>, y: &DVector<f64>) -> Option<DVector<f64>> {
    LeastSquaresQr::new(a).solve(y)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::lanes::{Kernel, dispatch, dispatch_portable};

    /// The set-up of a fit written row by row, as fogcal computed it before its columns were
    /// computed a column at a time (what the committed baseline tables were made with):
    /// `(mean_value, mean_derivative, value_weights, derivative_weights)`.
    fn row_by_row(samples: usize, degree: usize, duration_s: f64) -> [Vec<f64>; 4] {
        let cols = degree + 1;
        let tau = |i: usize| ChebyshevFit::tau(i, samples);
        let mut phi = DMatrix::zeros(samples, cols);
        let mut row = vec![0.0; cols];
        for i in 0..samples {
            chebyshev(tau(i), &mut row);
            for m in 0..cols {
                phi[(i, m)] = row[m];
            }
        }
        let n = samples as f64;
        let mean_value: Vec<f64> = (0..cols).map(|m| phi.column(m).sum() / n).collect();
        let r = phi.qr().r();
        let mut mean_derivative = vec![0.0; cols];
        let mut dt = vec![0.0; cols];
        for i in 0..samples {
            chebyshev(tau(i), &mut row);
            for m in 1..cols {
                dt[m] = if m == 1 {
                    1.0
                } else if m == 2 {
                    4.0 * tau(i)
                } else {
                    2.0 * m as f64 * row[m - 1] + (m as f64 / (m as f64 - 2.0)) * dt[m - 2]
                };
            }
            for m in 1..cols {
                mean_derivative[m] += dt[m];
            }
        }
        for x in &mut mean_derivative {
            *x *= 2.0 / duration_s / n;
        }
        let mut weights = |mu: &[f64]| -> Vec<f64> {
            let b: Vec<[f64; 1]> = mu.iter().map(|&x| [x]).collect();
            let g: Vec<f64> = seminormal_solve(&r, b).into_iter().map(|[x]| x).collect();
            (0..samples)
                .map(|i| {
                    chebyshev(tau(i), &mut row);
                    row.iter().zip(&g).map(|(t, g)| t * g).sum()
                })
                .collect()
        };
        let value_weights = weights(&mean_value);
        let derivative_weights = weights(&mean_derivative);
        [
            mean_value,
            mean_derivative,
            value_weights,
            derivative_weights,
        ]
    }

    #[test]
    fn a_fit_set_up_by_columns_has_the_numbers_of_the_row_by_row_formulation() {
        let bits = |v: &[f64]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
        for (samples, degree, duration_s) in [
            (60_001, 12, 600.0),
            (601, 12, 60.0),
            (13, 12, 1.2),
            (1001, 0, 10.0),
            (1001, 1, 10.0),
            (1001, 2, 10.0),
            (1001, 3, 10.0),
            (4000, 7, 123.4),
        ] {
            let fit = ChebyshevFit::new(samples, degree, duration_s).unwrap();
            let expected = row_by_row(samples, degree, duration_s);
            let got = [
                fit.mean_value_weights(),
                fit.mean_derivative_weights(),
                fit.sample_value_weights(),
                fit.sample_derivative_weights(),
            ];
            for (what, (e, g)) in ["mean value", "mean derivative", "value", "derivative"]
                .iter()
                .zip(expected.iter().zip(got))
            {
                assert!(
                    bits(e) == bits(g),
                    "{what} weights of {samples} samples, degree {degree}"
                );
            }
        }
    }

    /// The residual RMS of sixteen records, `V::N` at a time in lanes, as bits.
    struct Rms<'a> {
        fit: &'a ChebyshevFit,
        records: &'a [Vec<[f64; 3]>],
    }

    impl Kernel for &Rms<'_> {
        type Output = Vec<[u64; 3]>;
        #[inline(always)]
        fn run<V: Lanes>(self) -> Vec<[u64; 3]> {
            let mut out = Vec::new();
            for batch in self.records.chunks(V::N) {
                let mut samples = Vec::new();
                for k in 0..self.fit.samples() {
                    for j in 0..3 {
                        samples.extend(batch.iter().map(|r| r[k][j]));
                    }
                }
                let rms = self.fit.residual_rms_lanes::<V, 3>(&samples);
                out.extend(rms.iter().map(|r| r.map(f64::to_bits)));
            }
            out
        }
    }

    #[test]
    fn residuals_in_lanes_are_the_bits_of_fit() {
        let n = 601;
        let fit = ChebyshevFit::new(n, 12, 60.0).unwrap();
        let records: Vec<Vec<[f64; 3]>> = (0..MAX_LANES)
            .map(|l| {
                (0..n)
                    .map(|k| {
                        let t = k as f64 * 0.1 + l as f64;
                        [
                            1e-3 * t.sin(),
                            2e-4 * t * t - 0.5,
                            (3.0 * t).cos() * 1e-9 * l as f64,
                        ]
                    })
                    .collect()
            })
            .collect();
        let expected: Vec<[u64; 3]> = records
            .iter()
            .map(|r| fit.fit(r).residual_rms.map(f64::to_bits))
            .collect();
        let rms = Rms {
            fit: &fit,
            records: &records,
        };
        for lanes in [1, 2, 4, 8, 16] {
            assert_eq!(dispatch(lanes, &rms), expected, "{lanes} lanes");
            assert_eq!(
                dispatch_portable(lanes, &rms),
                expected,
                "{lanes} portable lanes"
            );
        }
    }

    #[test]
    fn recovers_a_polynomial_exactly() {
        // A degree-5 polynomial in t is fitted at degree 12 with ~0 residual.
        let n = 6001;
        let duration = 600.0;
        let fit = ChebyshevFit::new(n, 12, duration).unwrap();
        let p = |t: f64| 1e-3 + 2e-4 * t - 3e-7 * t * t + 1e-9 * t.powi(3) - 2e-12 * t.powi(5);
        let dp = |t: f64| 2e-4 - 6e-7 * t + 3e-9 * t * t - 1e-11 * t.powi(4);
        let record: Vec<[f64; 1]> = (0..n)
            .map(|i| [p(i as f64 * duration / (n - 1) as f64)])
            .collect();
        let f = fit.fit(&record);
        let scale = record.iter().map(|r| r[0].abs()).fold(0.0, f64::max);
        assert!(f.residual_rms[0] < 1e-14 * scale, "{:e}", f.residual_rms[0]);
        // Means of value and derivative from the weights match the analytic ones.
        let mean_v: f64 = f
            .coefficients
            .iter()
            .zip(fit.mean_value_weights())
            .map(|(c, w)| c[0] * w)
            .sum();
        let mean_d: f64 = f
            .coefficients
            .iter()
            .zip(fit.mean_derivative_weights())
            .map(|(c, w)| c[0] * w)
            .sum();
        let ts: Vec<f64> = (0..n)
            .map(|i| i as f64 * duration / (n - 1) as f64)
            .collect();
        let exact_v = ts.iter().map(|&t| p(t)).sum::<f64>() / n as f64;
        let exact_d = ts.iter().map(|&t| dp(t)).sum::<f64>() / n as f64;
        assert!(
            ((mean_v - exact_v) / exact_v).abs() < 1e-12,
            "{mean_v} {exact_v}"
        );
        assert!(
            ((mean_d - exact_d) / exact_d).abs() < 1e-11,
            "{mean_d} {exact_d}"
        );
    }

    #[test]
    fn seminormal_solution_equals_full_qr() {
        // On noisy, non-polynomial data the coefficients equal those of a full QR solve.
        let n = 2001;
        let fit = ChebyshevFit::new(n, 12, 100.0).unwrap();
        let mut state = 12345u64;
        let mut noise = || {
            state = state
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            ((state >> 11) as f64 / (1u64 << 53) as f64) - 0.5
        };
        let record: Vec<[f64; 2]> = (0..n)
            .map(|i| {
                let t = i as f64 / (n - 1) as f64;
                [(7.0 * t).sin() + 1e-3 * noise(), (3.0 * t).exp() * 1e-3]
            })
            .collect();
        let f = fit.fit(&record);
        let phi = fit.design();
        for j in 0..2 {
            let y = DVector::from_iterator(n, record.iter().map(|r| r[j]));
            let c = least_squares_qr(&phi, &y).unwrap();
            let scale = c.amax();
            for m in 0..=12 {
                assert!(
                    (f.coefficients[m][j] - c[m]).abs() < 1e-13 * scale,
                    "m={m} j={j}"
                );
            }
            let resid = (&y - &phi * &c).norm() / (n as f64).sqrt();
            let y_scale = y.amax();
            assert!(
                (f.residual_rms[j] - resid).abs() < 1e-10 * resid + 1e-14 * y_scale,
                "j={j}"
            );
        }
        // The basis is well conditioned on the grid (the premise of the seminormal equations).
        let sv = phi.singular_values();
        let cond = sv.max() / sv.min();
        assert!(cond < 10.0, "cond {cond}");
    }

    #[test]
    fn derivative_weights_match_finite_differences_of_value_weights() {
        // d/dt of T_m averaged over the grid equals (T_m(1) - T_m(-1)) / T up to the
        // trapezoid-vs-mean difference, which vanishes as N grows.
        let fit = ChebyshevFit::new(100_001, 6, 50.0).unwrap();
        for (m, w) in fit.mean_derivative_weights().iter().enumerate() {
            let exact = (1.0 - if m % 2 == 0 { 1.0 } else { -1.0 }) / 50.0;
            assert!((w - exact).abs() < 1e-3, "m={m}: {w} vs {exact}");
        }
    }

    #[test]
    fn sample_weights_give_the_means_of_the_fit() {
        let n = 3001;
        let fit = ChebyshevFit::new(n, 12, 300.0).unwrap();
        let record: Vec<[f64; 2]> = (0..n)
            .map(|i| {
                let t = i as f64 * 0.1;
                [
                    (t / 40.0).sin() * 1e-3 + 1e-9 * ((i * 7919) % 13) as f64,
                    1.0 + t * t * 1e-4,
                ]
            })
            .collect();
        let f = fit.fit(&record);
        let pairs = [
            (fit.mean_value_weights(), fit.sample_value_weights(), 1e-13),
            (
                fit.mean_derivative_weights(),
                fit.sample_derivative_weights(),
                1e-12,
            ),
        ];
        for (per_coefficient, per_sample, tol) in pairs {
            for j in 0..2 {
                let from_c: f64 = f
                    .coefficients
                    .iter()
                    .zip(per_coefficient)
                    .map(|(c, w)| c[j] * w)
                    .sum();
                let from_w: f64 = record.iter().zip(per_sample).map(|(y, w)| y[j] * w).sum();
                assert!(
                    (from_c - from_w).abs() <= tol * from_c.abs(),
                    "{from_c} {from_w}"
                );
            }
        }
    }

    #[test]
    fn fits_of_one_grid_are_set_up_once_and_are_the_fresh_fit() {
        let mut fits = Fits::default();
        let a = fits.get(6001, 12, 60.0).unwrap();
        let b = fits.get(6001, 12, 60.0).unwrap();
        assert!(Arc::ptr_eq(&a, &b), "the same grid shares its fit");
        let fresh = ChebyshevFit::new(6001, 12, 60.0).unwrap();
        let bits = |w: &[f64]| w.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
        assert_eq!(
            bits(a.sample_value_weights()),
            bits(fresh.sample_value_weights())
        );
        assert_eq!(
            bits(a.sample_derivative_weights()),
            bits(fresh.sample_derivative_weights())
        );
        // Any other samples, degree or duration is another fit.
        for other in [
            fits.get(6002, 12, 60.0).unwrap(),
            fits.get(6001, 11, 60.0).unwrap(),
            fits.get(6001, 12, 60.000_000_000_1).unwrap(),
        ] {
            assert!(!Arc::ptr_eq(&a, &other));
        }
        assert_eq!(
            fits.get(10, 12, 1.0).unwrap_err(),
            FitError::TooFewSamples {
                degree: 12,
                samples: 10
            }
        );
    }

    #[test]
    fn too_few_samples_is_an_error() {
        assert_eq!(
            ChebyshevFit::new(10, 12, 1.0).unwrap_err(),
            FitError::TooFewSamples {
                degree: 12,
                samples: 10
            }
        );
    }
}
