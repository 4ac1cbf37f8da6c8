//! Accuracy without Monte Carlo: the predicted standard deviation of every estimate of one
//! experiment, and the Cramér-Rao bound ([`crate::model::bound`]), from the noise model alone.
//!
//! # Method
//! To first order every estimate is linear in the gyro noise samples,
//! `error_q = sum_k sum_i w_q(k, i) . n(k, i)` over orientations `k` and samples `i`, so its
//! variance follows from the weights and the noise covariance without drawing a random number:
//!
//! 1. the noiseless chain ([`Experiment::run_unit`] without noise) gives, pass by pass, the
//!    estimate fed back into the computer ("the estimate in use") and the noiseless estimates;
//! 2. per orientation, [`sensitivity`] linearises the chain of every pass about that pass's
//!    noiseless run and gives the weights `M_pk(i)` of each method's drift on the noise (exact
//!    for the traditional method, first order for the paper method), and
//!    [`covariance::PairSums`] the covariance sums of every pair of passes (the same record
//!    feeds every pass, so the passes' errors are correlated);
//! 3. every solver is linear in the `3K` drift components: its map `c_q` is read off the solver
//!    itself ([`calibration::estimate`] on unit drifts), and so is the feedback's `F`;
//! 4. **feedback**: pass `p` compensates with the estimate of pass `p - 1`, whose noise error
//!    `e = F D_(p-1)` changes the drifts of pass `p` by `J_p e`, with, per orientation,
//!    `J_pk e = (I - G_pk) (dN (omega_k + r_pk) + dC) + dN (d_pk - r_pk)`: `G_pk` the chain's
//!    response to a constant noise (`sum_i M_pk(i)`, alignment included), `r_pk` the residual
//!    drift the computer sees and `d_pk` the one it identifies (noiseless). So the drift errors
//!    are `D_p = sum_(r <= p) T_pr W_r n`, `T_pp = I`, `T_pr = J_p F T_(p-1)r`, and
//!    `Var(q) = sum_k sum_(r, s <= p) a_rk^T Cov(W_rk n_k, W_sk n_k) a_sk`, `a_r = T_pr^T c_q`,
//!    over independent orientations (the traditional method has `G = I`, `d = r`: `J = 0`).
//!    `G - I` is about 2e-6 with the reference alignment (the navigator's transport-rate
//!    update is a half step late: `h omega_s^2 T / 4`), 3e-4 with sensor alignment, and up to
//!    1e-2 without yaw reset, where the alignment's heading error stays in the run.
//!
//! The weights do not depend on the noise, so the expensive part ([`Plan::orientation_sums`],
//! or [`Plan::batch_sums`] for several orientations in vector lanes) serves every noise level and
//! noise model of a sweep ([`Plan::predict`] combines them).
//!
//! First order: the chain of each pass is linearised about its noiseless run; exact otherwise
//! (the test `first_order_errors_are_the_real_chains_errors` compares the predicted error of
//! every estimate of every pass with the real chain's, noise sample by noise sample). Left out:
//! terms of second order in the noise (the nonlinearity of large noise).

pub mod covariance;
mod matrix;
pub mod sensitivity;

use std::ops::Range;

use nalgebra::{DMatrix, DVector, Matrix3, Vector3};

use crate::model::bound::{self, CramerRao};
use crate::model::calibration::{self, CalibrationError, Solver};
use crate::model::coefficients::{GyroErrors, Quantity};
use crate::model::experiment::{Experiment, PassOutcome, RunError, UnitNoise};
use crate::model::lanes::Width;
use crate::model::navigator::{Compensation, SingularCompensation};
use crate::model::noise::NoiseModel;
use crate::model::polyfit::{FitError, Fits};
use crate::model::spec::{ExperimentSpec, Feedback, Method};

use covariance::{CovarianceBasis, MissingCorrelationTime, PairSums};
use sensitivity::{DriftWeights, LinearChain};

/// Why a prediction cannot be computed.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum PredictError {
    /// The noiseless chain itself fails (the sweep's units would fail too).
    #[error("the noiseless chain fails: {0}")]
    Chain(#[from] RunError),
    /// The polynomial fit of the run cannot be set up.
    #[error("polynomial fit: {0}")]
    Fit(#[from] FitError),
    /// An estimate in use cannot compensate the gyros.
    #[error("pass {pass}, orientation {orientation}: {source}")]
    Compensation {
        /// Pass of the estimate.
        pass: u32,
        /// 1-based.
        orientation: u32,
        /// The failure.
        source: SingularCompensation,
    },
    /// A solver refuses unit drifts (it refused the noiseless chain first).
    #[error("the linear map of solver {0}: {1}")]
    Solver(Solver, CalibrationError),
    /// The sums were built without a correlation time that a noise model asks for.
    #[error(transparent)]
    CorrelationTime(#[from] MissingCorrelationTime),
    /// The noise is so large that its variance, or a predicted variance, is not a finite
    /// number (the sweep's units overflow too).
    #[error(
        "the noise sigma = {sigma_rad_s:e} rad/s gives a non-finite variance: use a noise level whose square is finite"
    )]
    NonFiniteNoise {
        /// The white noise level, rad/s.
        sigma_rad_s: f64,
    },
}

/// The linear map of one solver: `estimate_q = sum_k c_qk . d_k` for the total drifts `d_k`
/// (body axes, rad/s), internal units.
#[derive(Debug, Clone, PartialEq)]
pub struct SolverMap {
    /// The solver.
    pub solver: Solver,
    /// Per quantity of the solver, `c_q` (`3K`: orientation `k`'s drift at `3k..3k+3`).
    pub rows: Vec<(Quantity, DVector<f64>)>,
}

/// `f(d)` on the unit drifts: column `j` is `f` of the drifts that are all zero but component
/// `j` (orientation `j / 3`, body axis `j % 3`), which is 1 rad/s.
fn on_unit_drifts<T>(
    k: usize,
    mut f: impl FnMut(&[Vector3<f64>]) -> Result<T, CalibrationError>,
) -> Result<Vec<T>, CalibrationError> {
    let mut drifts = vec![Vector3::zeros(); k];
    (0..3 * k)
        .map(|j| {
            drifts[j / 3][j % 3] = 1.0;
            let out = f(&drifts);
            drifts[j / 3][j % 3] = 0.0;
            out
        })
        .collect()
}

impl SolverMap {
    /// Reads the map off [`calibration::Designs::estimate`], which is linear in the drifts.
    fn new(solver: Solver, exp: &Experiment) -> Result<Self, PredictError> {
        let k = exp.orientation_count();
        let estimates = on_unit_drifts(k, |d| exp.designs().estimate(solver, d))
            .map_err(|e| PredictError::Solver(solver, e))?;
        let rows = solver
            .quantities()
            .iter()
            .map(|&q| {
                let c = estimates
                    .iter()
                    .map(|e| e.value(q).expect("the solver determines its quantities"));
                (q, DVector::from_iterator(3 * k, c))
            })
            .collect();
        Ok(Self { solver, rows })
    }
}

/// The feedback `F`: the fed-back coefficients (`N` row by row, then `C`) as a linear map of
/// the `3K` drifts.
fn feedback_map(exp: &Experiment, spec: &ExperimentSpec) -> Result<DMatrix<f64>, PredictError> {
    let solver = match spec.feedback {
        Feedback::Vector => Solver::Vector,
        Feedback::Scalar => spec.solver,
    };
    let k = exp.orientation_count();
    let columns = on_unit_drifts(k, |d| {
        calibration::estimate(solver, &spec.site, exp.orientations(), d).map(|e| e.feedback())
    })
    .map_err(|e| PredictError::Solver(solver, e))?;
    Ok(DMatrix::from_fn(12, 3 * k, |i, j| {
        coefficient_vector(&columns[j])[i]
    }))
}

/// `(N row by row, C)`.
fn coefficient_vector(e: &GyroErrors) -> [f64; 12] {
    let (n, c) = (e.n_matrix(), e.bias());
    std::array::from_fn(|i| if i < 9 { n[(i / 3, i % 3)] } else { c[i - 9] })
}

/// The paper method's sums of one orientation over every pass.
#[derive(Debug, Clone, PartialEq)]
pub struct OrientationSums {
    /// The covariance sums of the autonomous weights of every pair of passes
    /// ([`PairSums::pair_index`] order).
    pub pairs: Vec<CovarianceBasis>,
    /// Per pass, the response `G` of the drift to a constant noise (alignment included).
    pub gains: Vec<Matrix3<f64>>,
    /// Per pass, with sensor alignment, the weight of each alignment sample.
    pub alignment: Vec<Option<Matrix3<f64>>>,
}

/// What every prediction of one linearised chain shares whatever its noise level
/// ([`Plan::basis`]): each orientation's sums, the paper method's feedback propagation, the
/// covariance sums of the traditional averages and of the alignment record.
#[derive(Debug, Clone)]
pub struct Basis {
    sums: Vec<OrientationSums>,
    propagation: Vec<Vec<DMatrix<f64>>>,
    traditional: CovarianceBasis,
    alignment: Option<CovarianceBasis>,
}

/// The predicted spread of one estimate.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct QuantityPrediction {
    /// Feedback pass.
    pub pass: u32,
    /// Identification method.
    pub method: Method,
    /// Solver.
    pub solver: Solver,
    /// The estimated quantity.
    pub quantity: Quantity,
    /// True value, internal units (rad/s, rad).
    pub truth: f64,
    /// The error of the noiseless chain (the first-order mean error), internal units.
    pub noiseless_error: f64,
    /// Predicted standard deviation of the estimate, internal units.
    pub std: f64,
    /// The Cramér-Rao bound on that standard deviation; `None` if the samples cannot identify
    /// the quantity.
    pub bound: Option<f64>,
}

/// Everything of one experiment that does not depend on the noise.
#[derive(Debug, Clone)]
pub struct Plan {
    spec: ExperimentSpec,
    chain: LinearChain,
    /// The noiseless chain, pass by pass.
    noiseless: Vec<PassOutcome>,
    maps: Vec<SolverMap>,
    feedback: DMatrix<f64>,
}

impl Plan {
    /// Runs the noiseless chain of `spec` and reads off the solvers' linear maps.
    pub fn new(spec: &ExperimentSpec) -> Result<Self, PredictError> {
        Self::with_fits(spec, &mut Fits::default())
    }

    /// [`Self::new`], its polynomial fits taken from `fits` (those of the sweep's experiments:
    /// the noiseless chain and the linear chain have their timing) and those set up added to it.
    pub fn with_fits(spec: &ExperimentSpec, fits: &mut Fits) -> Result<Self, PredictError> {
        let mut noiseless = spec.clone();
        noiseless.noise_model = NoiseModel::white();
        let exp = Experiment::with_fits(&noiseless, fits)?;
        let passes = exp.run_unit(&UnitNoise {
            sigma_index: 0,
            sigma_rad_s: 0.0,
            seed: 0,
        })?;
        let maps = exp
            .solvers()
            .iter()
            .map(|&s| SolverMap::new(s, &exp))
            .collect::<Result<_, _>>()?;
        Ok(Self {
            feedback: feedback_map(&exp, spec)?,
            spec: noiseless,
            chain: LinearChain::with_fits(spec, fits)?,
            noiseless: passes,
            maps,
        })
    }

    /// Passes of the experiment.
    pub fn passes(&self) -> u32 {
        self.noiseless.len() as u32
    }

    /// Orientations of the experiment.
    pub fn orientation_count(&self) -> usize {
        self.spec.orientations.len()
    }

    /// The solvers' linear maps.
    pub fn solver_maps(&self) -> &[SolverMap] {
        &self.maps
    }

    /// The noiseless chain, pass by pass.
    pub fn noiseless(&self) -> &[PassOutcome] {
        &self.noiseless
    }

    fn compensation_error(pass: u32, k: usize) -> impl Fn(SingularCompensation) -> PredictError {
        move |source| PredictError::Compensation {
            pass,
            orientation: k as u32 + 1,
            source,
        }
    }

    /// The weights of `method`'s drift in orientation `k` (0-based) of `pass` (materialised:
    /// for tests and explicit noise; [`Self::orientation_sums`] does not store them).
    pub fn weights(
        &self,
        pass: u32,
        method: Method,
        k: usize,
    ) -> Result<DriftWeights, PredictError> {
        let used = self.noiseless[pass as usize].used.get(method);
        self.chain
            .weights(method, k, used)
            .map_err(Self::compensation_error(pass, k))
    }

    /// The paper method's sums of orientation `k` over every pass, for the bias-instability
    /// correlation times `taus` ([`covariance::correlation_times`]): the expensive part, one
    /// backward pass through the linearised chain of every pass.
    pub fn orientation_sums(
        &self,
        k: usize,
        taus: &[(usize, f64)],
    ) -> Result<OrientationSums, PredictError> {
        Ok(self.batch_sums(k..k + 1, taus)?.swap_remove(0))
    }

    /// [`Self::orientation_sums`] of the orientations `ks` (at most 8, e.g. a batch of
    /// [`Self::orientation_batches`]), stepped together one per vector lane: the same sums as
    /// one at a time, bit for bit, in a fraction of the time.
    ///
    /// # Panics
    /// If `ks` is empty or holds more than 8 orientations.
    pub fn batch_sums(
        &self,
        ks: Range<usize>,
        taus: &[(usize, f64)],
    ) -> Result<Vec<OrientationSums>, PredictError> {
        let used: Vec<GyroErrors> = self.noiseless.iter().map(|p| p.used.paper).collect();
        let sums = self
            .chain
            .paper_sums(ks, &used, taus)
            .map_err(|f| Self::compensation_error(f.pass, f.orientation)(f.source))?;
        Ok(sums
            .into_iter()
            .map(|s| {
                let mut gains = s.autonomous;
                for (g, a) in gains.iter_mut().zip(&s.alignment) {
                    if let Some((m, count)) = a {
                        *g += m * *count as f64;
                    }
                }
                OrientationSums {
                    pairs: s.pairs,
                    gains,
                    alignment: s.alignment.into_iter().map(|a| a.map(|(m, _)| m)).collect(),
                }
            })
            .collect())
    }

    /// The orientations in batches for [`Self::batch_sums`] at `width` lanes, at most 8: as many
    /// as the width holds, then the rest in the widest batches that fit ([`Width::batch`], as
    /// the sweep batches its orientation runs). The adjoint carries too much state per lane for
    /// two registers' chains (16 lanes, the CPU's default width with AVX-512F, measured slower:
    /// 12 orientations in 133-170 ms of CPU against 106-112 ms as 8 + 4; docs/performance.md).
    pub fn orientation_batches(&self, width: Width) -> Vec<Range<usize>> {
        let width = width.min(Width::Eight);
        let (mut k, end) = (0, self.orientation_count());
        let mut out = Vec::new();
        while k < end {
            let lanes = width.batch(end - k);
            out.push(k..k + lanes);
            k += lanes;
        }
        out
    }

    /// The basis of every prediction of this chain ([`Basis`]), from the sums of its
    /// orientations in their order ([`Self::batch_sums`] or [`Self::orientation_sums`]) and the
    /// correlation times `taus` of the noise models to be predicted.
    pub fn basis(&self, sums: Vec<OrientationSums>, taus: &[(usize, f64)]) -> Basis {
        let gains: Vec<Vec<_>> = sums.iter().map(|s| s.gains.clone()).collect();
        Basis {
            propagation: self.propagation(&gains),
            traditional: self.traditional_basis(taus),
            alignment: self.alignment_basis(taus),
            sums,
        }
    }

    /// The sums of the mean of a record, `I / N` on every sample: the traditional method's
    /// weights in every orientation and pass.
    pub fn traditional_basis(&self, taus: &[(usize, f64)]) -> CovarianceBasis {
        let n = self.chain.steps();
        CovarianceBasis::new(
            &vec![Matrix3::identity() / n as f64; n],
            self.spec.dt(),
            taus,
        )
    }

    /// The sums of the alignment record's total, `I` on every alignment sample (`None` without
    /// sensor alignment).
    pub fn alignment_basis(&self, taus: &[(usize, f64)]) -> Option<CovarianceBasis> {
        let n = self.chain.alignment_steps();
        (n > 0).then(|| CovarianceBasis::new(&vec![Matrix3::identity(); n], self.spec.dt(), taus))
    }

    /// The feedback propagation of the paper method: `T[p][r]` (`3K x 3K`, `r <= p`) from the
    /// constant gains `gains[k][p]` (see the module doc).
    pub fn propagation(&self, gains: &[Vec<Matrix3<f64>>]) -> Vec<Vec<DMatrix<f64>>> {
        let n = 3 * self.orientation_count();
        let mut t: Vec<Vec<DMatrix<f64>>> = Vec::new();
        for p in 0..self.noiseless.len() {
            let mut row = Vec::with_capacity(p + 1);
            if p > 0 {
                let jf = self.feedback_jacobian(p, gains) * &self.feedback;
                for previous in t[p - 1].iter().take(p) {
                    row.push(&jf * previous);
                }
            }
            row.push(DMatrix::identity(n, n));
            t.push(row);
        }
        t
    }

    /// `J_p` (`3K x 12`): the change of pass `p`'s drifts with the estimate in use.
    fn feedback_jacobian(&self, p: usize, gains: &[Vec<Matrix3<f64>>]) -> DMatrix<f64> {
        let outcome = &self.noiseless[p];
        let used = &outcome.used.paper;
        let mut j = DMatrix::zeros(3 * self.orientation_count(), 12);
        for (k, o) in self.spec.orientations.iter().enumerate() {
            let omega = o.earth_rate_body(&self.spec.site);
            let comp = Compensation::new(used, &omega).expect("compensated the noiseless chain");
            let residual = comp.residual(&self.spec.truth.systematic_error(&omega));
            let identified = o.c_b_n.transpose() * outcome.orientations[k].paper.residual_nav;
            let i_g = Matrix3::identity() - gains[k][p];
            let (v, u) = (omega + residual, identified - residual);
            for row in 0..3 {
                for col in 0..3 {
                    // d/d(dN_col,c): (I - G)[., col] v_c + e_col u_c
                    for c in 0..3 {
                        let dn = 3 * col + c;
                        let direct = if row == col { u[c] } else { 0.0 };
                        j[(3 * k + row, dn)] = i_g[(row, col)] * v[c] + direct;
                    }
                    j[(3 * k + row, 9 + col)] = i_g[(row, col)];
                }
            }
        }
        j
    }

    /// The Cramér-Rao bound for white noise of std `sigma_rad_s` and the processes of `model`.
    pub fn bound(&self, sigma_rad_s: f64, model: &NoiseModel) -> CramerRao {
        let dt = self.spec.dt();
        let record = |n: usize| bound::record_information(sigma_rad_s, model, dt, n);
        let mut info = record(self.chain.steps());
        let align = self.chain.alignment_steps();
        if align > 0 {
            info = match (info, record(align)) {
                (Some(a), Some(b)) => Some(a + b),
                _ => None,
            };
        }
        CramerRao::new(&self.spec.site, &self.spec.orientations, info.as_ref())
    }

    /// The prediction of every method (of the specification), pass, solver and quantity for
    /// white noise of std `sigma_rad_s` and the processes of `model`, from the chain's
    /// [`Self::basis`] (made with `model`'s correlation times among its `taus`).
    pub fn predict(
        &self,
        basis: &Basis,
        sigma_rad_s: f64,
        model: &NoiseModel,
    ) -> Result<Vec<QuantityPrediction>, PredictError> {
        let Basis {
            sums,
            propagation,
            traditional,
            alignment,
        } = basis;
        let alignment = alignment.as_ref();
        let non_finite = PredictError::NonFiniteNoise { sigma_rad_s };
        if !(sigma_rad_s * sigma_rad_s).is_finite() {
            return Err(non_finite);
        }
        let bound = self.bound(sigma_rad_s, model);
        let paper = self.paper_covariances(sums, alignment, sigma_rad_s, model)?;
        let trad = traditional.covariance(sigma_rad_s, model)?;
        let mut out = Vec::new();
        for (p, outcome) in self.noiseless.iter().enumerate() {
            for &method in &self.spec.methods {
                for map in &self.maps {
                    let est = outcome
                        .method(method)
                        .estimate(map.solver)
                        .expect("every mapped solver is evaluated");
                    for (q, c) in &map.rows {
                        let var = match method {
                            Method::Traditional => {
                                (0..sums.len()).map(|k| quadratic(c, k, &trad, c, k)).sum()
                            }
                            Method::Paper => {
                                paper_variance(c, &propagation[p], &paper, self.noiseless.len())
                            }
                            Method::Kalman => {
                                unreachable!("{}", crate::model::experiment::STATIC_ONLY)
                            }
                        };
                        let truth = self.spec.truth.value(*q);
                        if !var.is_finite() {
                            return Err(non_finite);
                        }
                        out.push(QuantityPrediction {
                            pass: p as u32,
                            method,
                            solver: map.solver,
                            quantity: *q,
                            truth,
                            noiseless_error: est.value(*q).expect("the solver determines it")
                                - truth,
                            std: var.max(0.0).sqrt(),
                            bound: bound.std(*q),
                        });
                    }
                }
            }
        }
        Ok(out)
    }

    /// `Cov(W_rk n_k, W_sk n_k)` of the paper method per orientation `k` and pair of passes
    /// `r <= s` ([`PairSums::pair_index`] order), the alignment record included.
    fn paper_covariances(
        &self,
        sums: &[OrientationSums],
        alignment: Option<&CovarianceBasis>,
        sigma: f64,
        model: &NoiseModel,
    ) -> Result<Vec<Vec<Matrix3<f64>>>, PredictError> {
        let total = alignment.map(|b| b.covariance(sigma, model)).transpose()?;
        let passes = self.noiseless.len();
        sums.iter()
            .map(|o| {
                let mut out = Vec::with_capacity(o.pairs.len());
                for r in 0..passes {
                    for s in r..passes {
                        let mut c =
                            o.pairs[PairSums::pair_index(passes, r, s)].covariance(sigma, model)?;
                        if let (Some(v), Some(a), Some(b)) =
                            (&total, &o.alignment[r], &o.alignment[s])
                        {
                            c += a * v * b.transpose();
                        }
                        out.push(c);
                    }
                }
                Ok(out)
            })
            .collect()
    }
}

/// `x_k^T M y_l`: the 3-vector blocks `k` of `x` and `l` of `y` (`3K` vectors).
fn quadratic(x: &DVector<f64>, k: usize, m: &Matrix3<f64>, y: &DVector<f64>, l: usize) -> f64 {
    let xk = x.fixed_rows::<3>(3 * k);
    let yl = y.fixed_rows::<3>(3 * l);
    (xk.transpose() * m * yl)[0]
}

/// `Var(c^T D_p)` of the paper method: `sum_k sum_(r, s <= p) a_rk^T C_k(r, s) a_sk` with
/// `a_r = T_pr^T c`.
/// `n` is the number of passes of the sums.
fn paper_variance(
    c: &DVector<f64>,
    t: &[DMatrix<f64>],
    cov: &[Vec<Matrix3<f64>>],
    n: usize,
) -> f64 {
    let passes = t.len();
    let a: Vec<DVector<f64>> = t.iter().map(|t| t.transpose() * c).collect();
    let mut var = 0.0;
    for (k, ck) in cov.iter().enumerate() {
        for r in 0..passes {
            for s in r..passes {
                let m = &ck[PairSums::pair_index(n, r, s)];
                let v = quadratic(&a[r], k, m, &a[s], k);
                var += if r == s { v } else { 2.0 * v };
            }
        }
    }
    var
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::alignment::Alignment;
    use crate::model::prediction::sensitivity::tests::{regenerated_noise, short_spec};
    use crate::model::streams::Phase;
    use nalgebra::DMatrix;

    /// The first-order error of every estimate of a unit for its regenerated noise, against
    /// the errors of the real chain (noisy minus noiseless `Experiment::run_unit`): the largest
    /// difference per pass, relative to the largest error of the same solver, method and unit
    /// group (scale factors, biases, angles).
    fn pathwise(spec: &ExperimentSpec, sigma: f64, seed: u32) -> Vec<f64> {
        let plan = Plan::new(spec).unwrap();
        let exp = Experiment::new(spec).unwrap();
        let unit = UnitNoise {
            sigma_index: 0,
            sigma_rad_s: sigma,
            seed,
        };
        let noisy = exp.run_unit(&unit).unwrap();
        let n = spec.autonomous_samples;
        let na = if spec.alignment == Alignment::Sensors {
            spec.alignment_samples
        } else {
            0
        };
        let records: Vec<_> = (0..spec.orientations.len())
            .map(|k| {
                (
                    regenerated_noise(spec, k, &unit, Phase::Autonomous, n),
                    regenerated_noise(spec, k, &unit, Phase::Alignment, na),
                )
            })
            .collect();
        let mut worst = vec![0.0f64; plan.passes() as usize];
        for method in Method::STATIC {
            let weights: Vec<Vec<DriftWeights>> = (0..records.len())
                .map(|k| {
                    (0..plan.passes())
                        .map(|p| plan.weights(p, method, k).unwrap())
                        .collect()
                })
                .collect();
            // The direct drift errors of every pass, then the feedback's propagation.
            let direct: Vec<DVector<f64>> = (0..plan.passes() as usize)
                .map(|p| {
                    DVector::from_iterator(
                        3 * records.len(),
                        (0..records.len()).flat_map(|k| {
                            let d = weights[k][p].apply(&records[k].0, &records[k].1);
                            [d.x, d.y, d.z]
                        }),
                    )
                })
                .collect();
            let gains: Vec<Vec<Matrix3<f64>>> = weights
                .iter()
                .map(|w| w.iter().map(DriftWeights::constant_gain).collect())
                .collect();
            let t = match method {
                Method::Paper => plan.propagation(&gains),
                // The traditional chain has no feedback term: J = 0.
                Method::Kalman => unreachable!("the static scheme only"),
                Method::Traditional => (0..plan.passes() as usize)
                    .map(|p| {
                        let mut row = vec![DMatrix::zeros(direct[0].len(), direct[0].len()); p];
                        row.push(DMatrix::identity(direct[0].len(), direct[0].len()));
                        row
                    })
                    .collect(),
            };
            for pass in 0..plan.passes() {
                let drift_errors: DVector<f64> = (0..=pass as usize)
                    .map(|r| &t[pass as usize][r] * &direct[r])
                    .sum();
                let real = noisy[pass as usize].method(method);
                let quiet = plan.noiseless()[pass as usize].method(method);
                for map in plan.solver_maps() {
                    let (a, b) = (
                        real.estimate(map.solver).unwrap(),
                        quiet.estimate(map.solver).unwrap(),
                    );
                    let pairs: Vec<(Quantity, f64, f64)> = map
                        .rows
                        .iter()
                        .map(|(q, c)| {
                            let predicted = c.dot(&drift_errors);
                            (*q, a.value(*q).unwrap() - b.value(*q).unwrap(), predicted)
                        })
                        .collect();
                    for &(q, real, predicted) in &pairs {
                        let scale = pairs
                            .iter()
                            .filter(|(o, _, _)| o.unit() == q.unit())
                            .map(|(_, _, p)| p.abs())
                            .fold(0.0, f64::max);
                        assert!(scale > 0.0);
                        let w = &mut worst[pass as usize];
                        *w = w.max((real - predicted).abs() / scale);
                    }
                }
            }
        }
        worst
    }

    /// Every colored process of the experiment's tests, scaled by `f`.
    fn colored(f: f64) -> NoiseModel {
        let mut m = crate::model::experiment::tests::colored();
        let gm = m.bias_instability.as_mut().unwrap();
        gm.sigma_rad_s = gm.sigma_rad_s.map(|s| s * f);
        m.rate_random_walk = m.rate_random_walk.map(|k| k.map(|k| k * f));
        m.quantization_rad = m.quantization_rad.map(|q| q.map(|q| q * f));
        m
    }

    #[test]
    fn first_order_errors_are_the_real_chains_errors() {
        // Every pass, the feedback's propagation included. The noise is small, so that its
        // second-order terms stay below the test's 1e-7 (they scale with it: at ten times the
        // noise the later passes differ by 1.7e-7). Without yaw reset the sensor alignment's
        // heading error stays in the run and is nonlinear at the scale of psi / 2, so that
        // case takes still smaller noise, and its first pass, which starts 0.04 rad off in
        // heading, has a round-off floor near 1e-6 (measured: 1.6e-5, 1.7e-6, 8.6e-7, 6.5e-6
        // at sigma = 1e-9 ... 1e-12).
        for (yaw_reset, alignment, sigma, model, first) in [
            (true, Alignment::Reference, 1e-10, NoiseModel::white(), 1e-7),
            (true, Alignment::Reference, 1e-10, colored(1e-3), 1e-7),
            (true, Alignment::Sensors, 1e-10, colored(1e-3), 1e-7),
            (false, Alignment::Sensors, 1e-11, colored(1e-4), 2e-6),
        ] {
            let mut spec = short_spec(yaw_reset, alignment);
            spec.noise_model = model;
            spec.iterations = 2;
            let worst = pathwise(&spec, sigma, 3);
            let what = format!("yaw_reset {yaw_reset}, {alignment:?}, {model:?}: {worst:?}");
            assert!(worst[0] < first, "{what}");
            assert!(worst[1..].iter().all(|w| *w < 1e-7), "{what}");
        }
    }

    #[test]
    fn orientations_in_lanes_have_the_sums_of_one_at_a_time() {
        // Bit for bit, at every width and for a batch with lanes to spare, in every mode and
        // with every noise process's sums (the Gauss-Markov ones included).
        for (yaw_reset, alignment) in [(true, Alignment::Reference), (false, Alignment::Sensors)] {
            let mut spec = short_spec(yaw_reset, alignment);
            spec.noise_model = colored(1.0);
            spec.iterations = 2;
            let plan = Plan::new(&spec).unwrap();
            let taus = covariance::correlation_times(&[spec.noise_model]);
            assert!(!taus.is_empty());
            let single: Vec<_> = (0..plan.orientation_count())
                .map(|k| plan.orientation_sums(k, &taus).unwrap())
                .collect();
            for width in Width::ALL {
                let batches = plan.orientation_batches(width);
                assert!(batches.iter().all(|b| b.len() <= width.lanes().min(8)));
                let lanes: Vec<_> = batches
                    .into_iter()
                    .flat_map(|ks| plan.batch_sums(ks, &taus).unwrap())
                    .collect();
                assert_eq!(
                    lanes, single,
                    "{width:?}, yaw_reset {yaw_reset}, {alignment:?}"
                );
            }
            assert_eq!(plan.batch_sums(2..5, &taus).unwrap(), single[2..5]);
        }
    }

    /// Every prediction of `spec` for one noise.
    pub(crate) fn predictions(spec: &ExperimentSpec, sigma: f64) -> Vec<QuantityPrediction> {
        let plan = Plan::new(spec).unwrap();
        let taus = covariance::correlation_times(&[spec.noise_model]);
        let sums: Vec<_> = (0..plan.orientation_count())
            .map(|k| plan.orientation_sums(k, &taus).unwrap())
            .collect();
        plan.predict(&plan.basis(sums, &taus), sigma, &spec.noise_model)
            .unwrap()
    }

    #[test]
    fn traditional_white_noise_prediction_is_the_closed_form_of_the_averaging_estimator() {
        // With white noise the traditional drift error of an orientation is the mean of N
        // samples, covariance sigma^2 I / N, and each solver is a fixed linear map: the
        // variances follow from eq. (11) and the least-squares designs, written here anew.
        let spec = short_spec(true, Alignment::Reference);
        let (sigma, n) = (1e-7, spec.autonomous_samples as f64);
        let site = spec.site;
        let w0 = site.omega0();
        let (n2, n1) = site.latitude_rad.sin_cos();
        let var_s = sigma * sigma / (n * w0 * w0); // of S_d(k), |n_d| = 1
        let kb = 1.0 / (2.0 * 2f64.sqrt() * (n1 + n2));
        let kd = 1.0 / (2.0 * (n1 * n1 - n2 * n2));
        let c = 2.0 * n1 * n2;
        let closed_form = |q: Quantity| -> f64 {
            match q {
                Quantity::DkX | Quantity::DkY | Quantity::DkZ => 12.0 / 16.0 * var_s,
                Quantity::WnX => (kb * w0).powi(2) * var_s * (8.0 * (n1 / n2).powi(2) + 4.0),
                Quantity::WnY => (kb * w0).powi(2) * var_s * (8.0 * (n2 / n1).powi(2) + 4.0),
                Quantity::WnZ => (kb * w0).powi(2) * var_s * 12.0,
                _ => kd * kd * var_s * (4.0 + 8.0 * c * c),
            }
        };
        let n_d: Vec<Vector3<f64>> = spec.orientations.iter().map(|o| o.n_d(&site)).collect();
        let scalar = DMatrix::from_fn(12, 9, |k, j| {
            let v = &n_d[k];
            match j {
                0..=2 => v[j] * v[j],
                3..=5 => v[j - 3],
                6 => v.x * v.y,
                7 => v.y * v.z,
                _ => -v.x * v.z,
            }
        });
        let ls = (scalar.transpose() * &scalar).try_inverse().unwrap() * var_s;
        let least_squares = |q: Quantity| {
            let j = Quantity::SCALAR.iter().position(|&x| x == q).unwrap();
            ls[(j, j)] * if (3..6).contains(&j) { w0 * w0 } else { 1.0 }
        };
        let design = DMatrix::from_fn(12, 4, |k, j| if j < 3 { n_d[k][j] } else { 1.0 });
        let v = (design.transpose() * &design).try_inverse().unwrap() * var_s;
        let vector = |q: Quantity| match q {
            Quantity::WnX | Quantity::WnY | Quantity::WnZ => v[(3, 3)] * w0 * w0,
            Quantity::DXy => v[(1, 1)] + v[(0, 0)],
            Quantity::DYz => v[(2, 2)] + v[(1, 1)],
            Quantity::DXz => v[(2, 2)] + v[(0, 0)],
            // dk_i = N_ii; each v is one entry N_ij, i != j, of column j.
            Quantity::DkX => v[(0, 0)],
            Quantity::DkY => v[(1, 1)],
            Quantity::DkZ => v[(2, 2)],
            Quantity::VXy | Quantity::VZy => v[(1, 1)],
            Quantity::VYx | Quantity::VZx => v[(0, 0)],
            Quantity::VXz | Quantity::VYz => v[(2, 2)],
            acc => panic!("{acc}: the prediction has no accelerometer quantities"),
        };
        let mut checked = 0;
        for p in predictions(&spec, sigma) {
            if p.method != Method::Traditional {
                continue;
            }
            let exact = match p.solver {
                Solver::ClosedForm => closed_form(p.quantity),
                Solver::LeastSquares => least_squares(p.quantity),
                Solver::Vector => vector(p.quantity),
                Solver::Filter => unreachable!("no filter in the static scheme"),
            }
            .sqrt();
            let rel = (p.std - exact).abs() / exact;
            assert!(
                rel < 1e-10,
                "pass {} {} {}: {:e} vs {exact:e}",
                p.pass,
                p.solver,
                p.quantity.name(),
                p.std
            );
            checked += 1;
        }
        assert_eq!(checked, 4 * (9 + 9 + 15));
    }

    #[test]
    fn no_method_is_predicted_below_the_bound() {
        // For every solver, pass and quantity, at several latitudes (45 deg: the vector solver
        // only), noise models, both yaw modes and both alignments. The traditional method with
        // the vector solver reaches the bound under white noise (correlated or not: the twelve
        // equations of every gyro share one design, so per-gyro least squares is the
        // generalised one), unless the bound also counts samples it does not use (sensor
        // alignment's).
        let all = colored(1.0);
        let one = |f: fn(&mut NoiseModel, &NoiseModel)| {
            let mut m = NoiseModel::white();
            f(&mut m, &all);
            m
        };
        let models = [
            NoiseModel::white(),
            one(|m, a| m.white_cholesky = a.white_cholesky),
            one(|m, a| m.bias_instability = a.bias_instability),
            one(|m, a| m.rate_random_walk = a.rate_random_walk),
            one(|m, a| m.quantization_rad = a.quantization_rad),
            all,
        ];
        let mut cases = Vec::new();
        for lat in [58.0, 30.0, 45.0, 10.0, 80.0] {
            for m in &models {
                cases.push((lat, *m, true, Alignment::Reference));
            }
        }
        cases.push((58.0, all, false, Alignment::Reference));
        cases.push((58.0, all, true, Alignment::Sensors));
        cases.push((58.0, NoiseModel::white(), false, Alignment::Sensors));
        for (lat, m, yaw_reset, alignment) in cases {
            let mut spec = short_spec(yaw_reset, alignment);
            spec.site = crate::model::site::test_site(lat);
            spec.noise_model = m;
            spec.iterations = 2;
            for p in predictions(&spec, 1e-7) {
                let bound = p.bound.expect("the standard set identifies every quantity");
                let what = format!(
                    "lat {lat}, {m:?}, yaw_reset {yaw_reset}, {alignment:?}, pass {} {} {} {}: {:e} < {bound:e}",
                    p.pass,
                    p.method,
                    p.solver,
                    p.quantity.name(),
                    p.std
                );
                assert!(p.std >= bound * (1.0 - 1e-9), "{what}");
                let white = m.bias_instability.is_none()
                    && m.rate_random_walk.is_none()
                    && m.quantization_rad.is_none();
                let all_samples = alignment == Alignment::Reference;
                if white
                    && all_samples
                    && p.method == Method::Traditional
                    && p.solver == Solver::Vector
                {
                    assert!(p.std <= bound * (1.0 + 1e-9), "efficient: {what}");
                }
            }
        }
    }
}
