//! The chain of one orientation run linearised in the gyro noise: the weight of every noise
//! sample in the drift that each method identifies.
//!
//! # What is computed
//! For orientation `k`, a pass with the coefficient estimate `used` fed back, and a method, the
//! identified total drift in body axes (`MethodDrift::total_body` of
//! [`crate::model::experiment`]) is, to first order in the noise,
//!
//! ```text
//! d = d_0 + sum_i M(i) n(i)  (+ M_a sum_j n_a(j) with sensor alignment)
//! ```
//!
//! where `n(i)` is the gyro noise of autonomous sample `i = 1..=N` (body axes, rad/s: white,
//! bias instability, rate random walk and quantization error together), `n_a(j)` that of
//! alignment sample `j`, and `d_0` the drift of the noiseless run. [`DriftWeights`] holds the
//! 3x3 matrices `M(i)` and `M_a`.
//!
//! * **Traditional method**: the drift is the mean compensated output rebuilt with the estimate
//!   in use, which is exactly the mean raw gyro error, so `M(i) = I / N` and the relation is
//!   exact, not only first order.
//! * **Paper method**: the noise reaches the computer as the residual drift
//!   `dn(i) = C_t (I + N^)^-1 n(i) + const` (navigation axes; [`Compensation`](crate::model::navigator::Compensation)); the navigator
//!   ([`crate::model::navigator::step`]) is linearised about the noiseless trajectory of the pass
//!   (its tilts reach 1e-3 rad in the first pass: the linearisation is taken along it, not at
//!   rest); the output errors `X(i)` enter `F = sum_i (wd_i X(i)) - A sum_i (wv_i X(i))` through
//!   the fit's per-sample weights ([`crate::model::polyfit::ChebyshevFit::sample_value_weights`]); the north and east
//!   drifts are `F_1`, `F_3` (and the up drift `F_6` without yaw reset; with it, the up drift is
//!   the mean compensated gyro output, weight `e_up e_up^T C_t (I + N^)^-1 / N`); back in body axes
//!   the drift is rebuilt as `(I + N^) C_t^T d^n + ...`. The weights of `F` on every `dn(i)` come
//!   from one backward (adjoint) pass through the tangent-linear navigator: `O(N)` per
//!   orientation, for the two (three) drift components at once (`sensitivity/adjoint.rs`: by the
//!   blocks of the step's Jacobians, several orientations in vector lanes).
//!
//! # The tangent-linear step
//! State perturbation `ds = (dphi, dv_n, dv_e, dr_n, dr_e)`, with the attitude perturbation a
//! rotation vector on the left in navigation axes, `E -> exp([dphi x]) E`. One step of the
//! navigator, `E' = reset(R_nav E R_body)` with `R_nav = exp(-h [(u + w_en) x])`,
//! `R_body = exp(h [(u + dn) x])`, gives
//!
//! ```text
//! dphi' = T (R_nav dphi + J_l(a) da) + T R_pre J_r(b) db,   a = -h (u + w_en), da = -h dw_en,
//!                                                           b =  h (u + dn),   db =  h ddn,
//! ```
//!
//! with `J_l`, `J_r` the left and right Jacobians of SO(3) (to second order in the per-step
//! angle, ~1e-6 rad: the neglected terms are below 1e-19), `R_pre` the attitude before the yaw
//! reset and `T = P R_up(alpha)` for the reset (`P` keeps the Up component of the quaternion's
//! vector part at zero: `dphi_up = (dphi_n v_e - dphi_e v_n) / w`), `T = I` without it. The
//! velocity and position updates (specific force `g/2 ((E - I) e_up + (E' - I) e_up)`, Coriolis
//! and transport terms, trapezoidal positions) are differentiated as written in
//! `navigator/lanes.rs::finish_step`. The output errors are `X = (v_e, eps_n, v_n, eps_e, r_n,
//! r_e[, eps_up])` with `d eps = J_l(eps)^-1 dphi`.
//!
//! First order: exact derivatives of the discrete chain (the tests compare them with impulse
//! responses of the nonlinear chain to 1e-7). How the noise of the estimate fed back from the
//! previous pass reaches a pass is [`crate::model::prediction`]'s business (through
//! [`DriftWeights::constant_gain`]).
//!
//! Frames and signs as in [`crate::model::navigator`] and [`crate::model::output_errors`].

mod adjoint;

use std::ops::Range;

use nalgebra::{Matrix2x3, Matrix3, SMatrix, Vector3};

use crate::model::alignment::Alignment;
use crate::model::coefficients::GyroErrors;
use crate::model::error_model;
use crate::model::lanes;
use crate::model::navigator::{NavParams, SingularCompensation};
use crate::model::polyfit::{FitError, Fits};
use crate::model::prediction::covariance::CovarianceBasis;
use crate::model::site::{EAST, NORTH, Site, UP};
use crate::model::spec::{ExperimentSpec, Method};
use crate::model::turntable::Orientation;

use adjoint::PassSetup;

/// With sensor alignment, the weight of each alignment sample (all alike: the alignment uses
/// their mean) and their number; `None` with reference alignment.
pub type AlignmentWeights = Option<(Matrix3<f64>, usize)>;

/// The weights of the gyro noise samples in one method's identified drift, body axes.
#[derive(Debug, Clone, PartialEq)]
pub struct DriftWeights {
    /// `M(i)` for the autonomous samples `i = 1..=N`, in order: `d d / d n(i)` (3x3, body axes).
    pub autonomous: Vec<Matrix3<f64>>,
    /// With sensor alignment, the weight of each alignment sample (all alike: the alignment
    /// uses their mean) and their number.
    pub alignment: AlignmentWeights,
}

impl DriftWeights {
    /// `sum_i M(i) (+ N_a M_a)`: the response of the drift to a constant noise on every sample
    /// (alignment included). A chain that identifies a constant drift exactly has `I` here: the
    /// traditional method does; the paper method is about 2e-6 off with reference alignment (the
    /// navigator's half-step-late transport rate), 5e-4 in a first pass far from rest, and more
    /// with sensor alignment, whose heading error absorbs part of a constant east drift.
    pub fn constant_gain(&self) -> Matrix3<f64> {
        let auto: Matrix3<f64> = self.autonomous.iter().sum();
        auto + self
            .alignment
            .map_or(Matrix3::zeros(), |(m, n)| m * n as f64)
    }

    /// The first-order drift error for explicit noise samples (autonomous, and alignment when
    /// simulated), body axes, rad/s.
    pub fn apply(&self, autonomous: &[Vector3<f64>], alignment: &[Vector3<f64>]) -> Vector3<f64> {
        let mut d: Vector3<f64> = self
            .autonomous
            .iter()
            .zip(autonomous)
            .map(|(m, n)| m * n)
            .sum();
        if let Some((m, _)) = &self.alignment {
            d += alignment.iter().map(|n| m * n).sum::<Vector3<f64>>();
        }
        d
    }
}

/// The fixed parts of the linearised chain of one experiment (everything but the estimate in use).
#[derive(Debug, Clone)]
pub struct LinearChain {
    site: Site,
    truth: GyroErrors,
    orientations: Vec<Orientation>,
    nav: NavParams,
    /// Per-sample weights of the means of the fitted polynomial and of its derivative.
    value_weights: Vec<f64>,
    derivative_weights: Vec<f64>,
    /// The constant parts of the drifts' weights on the output errors.
    outputs: OutputWeights,
    steps: usize,
    alignment: Alignment,
    alignment_steps: usize,
}

impl LinearChain {
    /// The chain of `spec` (the same fit, error model and navigator as
    /// [`crate::model::experiment::Experiment::new`]).
    pub fn new(spec: &ExperimentSpec) -> Result<Self, FitError> {
        Self::with_fits(spec, &mut Fits::default())
    }

    /// [`Self::new`], the fit taken from `fits` (the experiment's own, when it has seen it).
    pub fn with_fits(spec: &ExperimentSpec, fits: &mut Fits) -> Result<Self, FitError> {
        let steps = spec.autonomous_samples;
        let fit = fits.get(steps + 1, spec.polynomial_degree, spec.autonomous_s)?;
        Ok(Self {
            site: spec.site,
            truth: spec.truth,
            orientations: spec.orientations.clone(),
            nav: NavParams::new(&spec.site, spec.dt(), spec.yaw_reset),
            value_weights: fit.sample_value_weights().to_vec(),
            derivative_weights: fit.sample_derivative_weights().to_vec(),
            outputs: OutputWeights::new(&error_model::full(&spec.site), spec.yaw_reset),
            steps,
            alignment: spec.alignment,
            alignment_steps: spec.alignment_samples,
        })
    }

    /// Autonomous samples per orientation run.
    pub fn steps(&self) -> usize {
        self.steps
    }

    /// Alignment samples per orientation run when the alignment is simulated, else 0.
    pub fn alignment_steps(&self) -> usize {
        match self.alignment {
            Alignment::Sensors => self.alignment_steps,
            Alignment::Reference => 0,
        }
    }

    /// The weights of `method`'s drift in orientation `k` (0-based) of a pass that compensates
    /// with `used`.
    pub fn weights(
        &self,
        method: Method,
        k: usize,
        used: &GyroErrors,
    ) -> Result<DriftWeights, SingularCompensation> {
        match method {
            Method::Traditional => Ok(DriftWeights {
                autonomous: vec![Matrix3::identity() / self.steps as f64; self.steps],
                alignment: None,
            }),
            Method::Paper => self.paper_weights(k, used),
            Method::Kalman => unreachable!("the prediction covers the static scheme only"),
        }
    }

    fn paper_weights(
        &self,
        k: usize,
        used: &GyroErrors,
    ) -> Result<DriftWeights, SingularCompensation> {
        let setup = vec![vec![PassSetup::new(self, k, used)?]];
        let mut collect = adjoint::Collect(Vec::with_capacity(self.steps));
        let up = adjoint::backward::<f64, _>(self, &setup, &mut collect);
        let mut autonomous = collect.0;
        autonomous.reverse();
        Ok(DriftWeights {
            autonomous,
            alignment: setup[0][0].alignment(self, &up[0][0]),
        })
    }

    /// The paper method's covariance sums of orientations `ks` (0-based, at most 8) in every pass
    /// (`used[p]` is the estimate in use in pass `p`), without storing the weights: one backward
    /// pass of every pass, the orientations stepped together one per vector lane (the same
    /// results as one at a time, bit for bit). `taus` are the bias-instability correlation times
    /// the sums serve ([`crate::model::prediction::covariance::correlation_times`]).
    ///
    /// # Panics
    /// If `ks` is empty or holds more than 8 orientations.
    pub fn paper_sums(
        &self,
        ks: Range<usize>,
        used: &[GyroErrors],
        taus: &[(usize, f64)],
    ) -> Result<Vec<PaperSums>, CompensationFailure> {
        let count = ks.len();
        let lanes = [1, 2, 4, 8]
            .into_iter()
            .find(|&n| n >= count && count > 0)
            .expect("1 to 8 orientations");
        // Lanes beyond the orientations repeat the last one (their sums are dropped).
        let setups = used
            .iter()
            .enumerate()
            .map(|(pass, u)| {
                (0..lanes)
                    .map(|l| {
                        let k = ks.start + l.min(count - 1);
                        PassSetup::new(self, k, u).map_err(|source| CompensationFailure {
                            pass: pass as u32,
                            orientation: k,
                            source,
                        })
                    })
                    .collect::<Result<Vec<_>, _>>()
            })
            .collect::<Result<Vec<_>, _>>()?;
        let kernel = adjoint::SumsKernel {
            chain: self,
            setups: &setups,
            taus,
        };
        let mut out = lanes::dispatch(lanes, kernel);
        out.truncate(count);
        Ok(out
            .into_iter()
            .map(|o| PaperSums {
                pairs: o.pairs,
                autonomous: o.totals,
                alignment: o.alignment,
            })
            .collect())
    }
}

/// The paper method's sums of one orientation over every pass ([`LinearChain::paper_sums`]).
#[derive(Debug, Clone, PartialEq)]
pub struct PaperSums {
    /// The covariance sums of the autonomous weights of every pair of passes
    /// ([`crate::model::prediction::covariance::PairSums::pair_index`] order).
    pub pairs: Vec<CovarianceBasis>,
    /// Per pass, `sum_i M(i)` over the autonomous samples.
    pub autonomous: Vec<Matrix3<f64>>,
    /// Per pass, the alignment weights.
    pub alignment: Vec<AlignmentWeights>,
}

/// An estimate in use cannot compensate the gyros of an orientation.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CompensationFailure {
    /// The pass of the estimate.
    pub pass: u32,
    /// The orientation, 0-based.
    pub orientation: usize,
    /// The failure.
    pub source: SingularCompensation,
}

/// Output rows (of `X = (v_e, eps_n, v_n, eps_e, r_n, r_e, eps_up)`) of the attitude errors
/// `eps` in navigation-axis order (north, up, east), of the velocities `(v_n, v_e)` and of the
/// positions `(r_n, r_e)`: the output map `dX = O ds` is `eps = J_l(eps)^-1 dphi` on the first
/// and the identity on the state's own velocities and positions.
const EPS_OUTPUTS: [usize; 3] = [1, 6, 3];
const VELOCITY_OUTPUTS: [usize; 2] = [2, 0];
const POSITION_OUTPUTS: [usize; 2] = [4, 5];

/// The weights of the identified drifts on the output errors of sample `i`,
/// `G_i = dF / dX_i = wd_i E - wv_i A` (7 outputs x 3 drift axes, navigation axes), for the
/// components of `F` that are drifts: north `F_1`, east `F_3`, and up `F_6` without yaw reset.
/// `E` picks the drift's own component of `X` and `A` holds the error model's rows of those
/// components (columns 0..6 with yaw reset: the reduced model). Both are constant: they are
/// stored once per chain, by the blocks of outputs that the adjoint's output map takes to the
/// state ([`adjoint`]): `E` is nonzero on the attitude outputs only, and both are zero on the
/// positions (the error model has no position columns), which the backward pass relies on.
#[derive(Debug, Clone)]
struct OutputWeights {
    /// `E` on the attitude outputs (rows north, up, east).
    direct: Matrix3<f64>,
    /// `A` on the attitude outputs and the velocities.
    eps: Matrix3<f64>,
    velocity: Matrix2x3<f64>,
}

impl OutputWeights {
    fn new(a_full: &SMatrix<f64, 7, 7>, yaw_reset: bool) -> Self {
        let (outputs, c): (&[(usize, usize)], usize) = if yaw_reset {
            (&[(1, NORTH), (3, EAST)], 6)
        } else {
            (&[(1, NORTH), (3, EAST), (6, UP)], 7)
        };
        let (mut e, mut a) = (SMatrix::<f64, 7, 3>::zeros(), SMatrix::<f64, 7, 3>::zeros());
        for &(f, axis) in outputs {
            e[(f, axis)] = 1.0;
            for j in 0..c {
                a[(j, axis)] = a_full[(f, j)];
            }
        }
        assert!(
            POSITION_OUTPUTS
                .iter()
                .all(|&j| a.row(j).iter().all(|&x| x == 0.0)),
            "the identification does not read the positions"
        );
        Self {
            direct: Matrix3::from_fn(|r, c| e[(EPS_OUTPUTS[r], c)]),
            eps: Matrix3::from_fn(|r, c| a[(EPS_OUTPUTS[r], c)]),
            velocity: Matrix2x3::from_fn(|r, c| a[(VELOCITY_OUTPUTS[r], c)]),
        }
    }
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;
    use crate::model::alignment;
    use crate::model::coefficients::Misalignment;
    use crate::model::experiment::{Estimates, Experiment, Scratch, UnitNoise};
    use crate::model::identification;
    use crate::model::imu::GyroRecord;
    use crate::model::navigator::{self, Compensation, NavState};
    use crate::model::noise::NoiseModel;
    use crate::model::output_errors;
    use crate::model::polyfit::ChebyshevFit;
    use crate::model::prediction::covariance;
    use crate::model::spec::test_spec;
    use crate::model::streams::{Phase, StreamKey};

    /// A short run: 60 s at 10 Hz, 600 samples.
    pub(crate) fn short_spec(yaw_reset: bool, alignment: Alignment) -> ExperimentSpec {
        let mut spec = test_spec(60.0);
        spec.rate_hz = 10.0;
        spec.autonomous_samples = 600;
        spec.polynomial_degree = 10;
        spec.yaw_reset = yaw_reset;
        spec.alignment = alignment;
        spec.alignment_samples = 50;
        spec
    }

    /// An estimate near the truth, as the computer uses in the passes after the first.
    pub(crate) fn near_truth(spec: &ExperimentSpec) -> GyroErrors {
        let t = spec.truth;
        GyroErrors {
            scale_factor: t.scale_factor.map(|k| k * (1.0 + 1e-3)),
            bias_rad_s: t.bias_rad_s.map(|b| b + 3e-9),
            misalignment_rad: Misalignment {
                xy: t.misalignment_rad.xy + 2e-6,
                zy: t.misalignment_rad.zy - 1e-6,
                ..t.misalignment_rad
            },
        }
    }

    /// The paper method's total drift of one orientation for explicit gyro noise, computed with
    /// the same public steps as `Experiment::run_orientation` (compensation, alignment, the
    /// nonlinear navigator, the fit's sample weights, identification, reconstruction).
    pub(crate) struct Replay {
        spec: ExperimentSpec,
        nav: NavParams,
        value_weights: Vec<f64>,
        derivative_weights: Vec<f64>,
    }

    impl Replay {
        pub(crate) fn new(spec: &ExperimentSpec) -> Self {
            let n = spec.autonomous_samples;
            let fit = ChebyshevFit::new(n + 1, spec.polynomial_degree, spec.autonomous_s).unwrap();
            Self {
                spec: spec.clone(),
                nav: NavParams::new(&spec.site, spec.dt(), spec.yaw_reset),
                value_weights: fit.sample_value_weights().to_vec(),
                derivative_weights: fit.sample_derivative_weights().to_vec(),
            }
        }

        /// The drift of orientation `k` (0-based) compensated with `used`.
        pub(crate) fn drift(
            &self,
            k: usize,
            used: &GyroErrors,
            autonomous: &[Vector3<f64>],
            alignment_noise: &[Vector3<f64>],
        ) -> Vector3<f64> {
            let spec = &self.spec;
            let site = spec.site;
            let o = spec.orientations[k];
            let omega_k = o.earth_rate_body(&site);
            let comp = Compensation::new(used, &omega_k).unwrap();
            let c_t = o.c_b_n;
            let sys = spec.truth.systematic_error(&omega_k);
            let eps0 = match spec.alignment {
                Alignment::Reference => Vector3::zeros(),
                Alignment::Sensors => {
                    let sum: Vector3<f64> = alignment_noise.iter().sum();
                    let mean = sys + sum / alignment_noise.len() as f64;
                    alignment::coarse_alignment_error(&site, &(c_t * comp.residual(&mean)))
                }
            };
            let mut x = NavState::at_rest(eps0);
            let (vw, dw) = (&self.value_weights, &self.derivative_weights);
            let mut mean_x = SMatrix::<f64, 7, 1>::zeros();
            let mut mean_dx = SMatrix::<f64, 7, 1>::zeros();
            let mut record = |i: usize, x: &NavState| {
                let y = SMatrix::<f64, 7, 1>::from(output_errors::output_errors(x));
                mean_x += y * vw[i];
                mean_dx += y * dw[i];
            };
            record(0, &x);
            let mut noise_sum = Vector3::zeros();
            for (i, z) in autonomous.iter().enumerate() {
                navigator::step(&self.nav, &mut x, &(c_t * comp.residual(&(sys + z))));
                record(i + 1, &x);
                noise_sum += z;
            }
            let mean_error = sys + noise_sum / autonomous.len() as f64;
            let up = (c_t * comp.residual(&mean_error))[UP];
            let paper_nav = if spec.yaw_reset {
                let a = error_model::reduced(&site);
                let (mx, mdx) = (
                    mean_x.fixed_rows::<6>(0).into_owned(),
                    mean_dx.fixed_rows::<6>(0).into_owned(),
                );
                identification::model_input_from_means(&a, &mx, &mdx, [0.0; 6]).drift_nav(up)
            } else {
                let a = error_model::full(&site);
                identification::model_input_from_means(&a, &mean_x, &mean_dx, [0.0; 7])
                    .drift_nav(up)
            };
            Compensation::reconstruct(used, &(c_t.transpose() * paper_nav), &omega_k)
        }
    }

    /// The noise of record `(seed, orientation k, phase)` of a unit, regenerated from its key as
    /// the experiment draws it (white times sigma plus the other processes), body axes.
    pub(crate) fn regenerated_noise(
        spec: &ExperimentSpec,
        k: usize,
        noise: &UnitNoise,
        phase: Phase,
        samples: usize,
    ) -> Vec<Vector3<f64>> {
        let key = StreamKey {
            master_seed: spec.master_seed,
            seed: noise.seed,
            orientation: k as u32 + 1,
            phase,
            sigma_index: (!spec.common_random_numbers).then_some(noise.sigma_index),
        };
        let mut rec = GyroRecord::with_model(
            &spec.truth,
            &spec.orientations[k],
            &spec.site,
            noise.sigma_rad_s,
            &spec.noise_model,
            spec.dt(),
            key,
        );
        (0..samples)
            .map(|_| {
                let n = rec.next_noise();
                n.white * noise.sigma_rad_s + n.other
            })
            .collect()
    }

    #[test]
    fn the_replay_is_the_experiments_chain() {
        // What makes the impulse responses below those of the real chain: with the record the
        // experiment draws, the replay gives its drift to round-off.
        for (yaw_reset, alignment, colored) in [
            (true, Alignment::Reference, false),
            (false, Alignment::Sensors, true),
        ] {
            let mut spec = short_spec(yaw_reset, alignment);
            if colored {
                spec.noise_model = crate::model::experiment::tests::colored();
            }
            let exp = Experiment::new(&spec).unwrap();
            let replay = Replay::new(&spec);
            let noise = UnitNoise {
                sigma_index: 0,
                sigma_rad_s: 1e-7,
                seed: 5,
            };
            let quiet = UnitNoise {
                sigma_rad_s: 0.0,
                ..noise
            };
            let mut white = spec.clone();
            white.noise_model = NoiseModel::white();
            let quiet_exp = Experiment::new(&white).unwrap();
            let mut scratch = Scratch::default();
            for (used, k) in [(GyroErrors::zero(), 3), (near_truth(&spec), 10)] {
                let estimates = Estimates {
                    paper: used,
                    traditional: used,
                    ..Estimates::initial()
                };
                let run = |e: &Experiment, u: &UnitNoise, s: &mut Scratch| {
                    e.run_orientation(k, 0, u, &estimates, s)
                        .unwrap()
                        .paper
                        .total_body
                };
                let noisy = run(&exp, &noise, &mut scratch);
                let noiseless = run(&quiet_exp, &quiet, &mut scratch);
                let auto = regenerated_noise(&spec, k, &noise, Phase::Autonomous, 600);
                let na = if alignment == Alignment::Sensors {
                    50
                } else {
                    0
                };
                let align = regenerated_noise(&spec, k, &noise, Phase::Alignment, na);
                let replayed = replay.drift(k, &used, &auto, &align);
                let effect = (noisy - noiseless).norm();
                assert!(effect > 1e-10, "{effect:e}");
                assert!(
                    (replayed - noisy).norm() <= 1e-9 * effect,
                    "yaw_reset {yaw_reset}, {alignment:?}, k {k}: {replayed} vs {noisy} (effect {effect:e})"
                );
                let zeros = |n: usize| vec![Vector3::zeros(); n];
                let quiet_replay = replay.drift(k, &used, &zeros(600), &zeros(na));
                assert!((quiet_replay - noiseless).norm() <= 1e-12 * noiseless.norm());
            }
        }
    }

    /// The impulse responses of the replayed chain: `M(i)` by central differences, one noise
    /// sample and axis at a time.
    fn impulse_weights(
        spec: &ExperimentSpec,
        k: usize,
        used: &GyroErrors,
        eps: f64,
    ) -> (Vec<Matrix3<f64>>, Option<Matrix3<f64>>) {
        let n = spec.autonomous_samples;
        let na = match spec.alignment {
            Alignment::Sensors => spec.alignment_samples,
            Alignment::Reference => 0,
        };
        let mut auto = vec![Vector3::zeros(); n];
        let mut align = vec![Vector3::zeros(); na];
        let replay = Replay::new(spec);
        let mut out = Vec::with_capacity(n);
        for i in 0..n {
            let mut m = Matrix3::zeros();
            for a in 0..3 {
                auto[i][a] = eps;
                let plus = replay.drift(k, used, &auto, &align);
                auto[i][a] = -eps;
                let minus = replay.drift(k, used, &auto, &align);
                auto[i][a] = 0.0;
                m.set_column(a, &((plus - minus) / (2.0 * eps)));
            }
            out.push(m);
        }
        // One alignment sample of eps turns the initial heading by about eps / (na U_n): smaller
        // impulses keep that angle in the linear range.
        let eps = eps * 1e-2;
        let alignment = (na > 0).then(|| {
            let mut m = Matrix3::zeros();
            for a in 0..3 {
                align[na / 2][a] = eps;
                let plus = replay.drift(k, used, &auto, &align);
                align[na / 2][a] = -eps;
                let minus = replay.drift(k, used, &auto, &align);
                align[na / 2][a] = 0.0;
                m.set_column(a, &((plus - minus) / (2.0 * eps)));
            }
            m
        });
        (out, alignment)
    }

    /// The dense Jacobians of one navigator step and the dense output map, written as the
    /// module doc states them: the reference of the blocks. `Phi` is returned less its identity
    /// blocks, and its near-identity factors (`T`, `R_nav`, `k_v`) are built from their small
    /// parts, so that the reference does not round them against 1 either (see
    /// [`adjoint`]'s `rotation_minus_identity`; rounded, the weights are off by 5e-13 at 60 000
    /// samples).
    mod dense {
        use super::super::*;
        use crate::model::navigator::{self, NavState, left_jacobian_inverse};
        use nalgebra::Matrix2;

        const STATE: usize = 7;
        /// `dF / dX_i = wd_i e_f - wv_i A^T e_f` per drift axis (columns), for the components of
        /// `F` that are drifts: north `F_1`, east `F_3`, and up `F_6` without yaw reset.
        pub(super) fn output_weight(chain: &LinearChain, i: usize) -> SMatrix<f64, 7, 3> {
            let (outputs, c): (&[(usize, usize)], usize) = if chain.nav.yaw_reset {
                (&[(1, NORTH), (3, EAST)], 6)
            } else {
                (&[(1, NORTH), (3, EAST), (6, UP)], 7)
            };
            let a_full = error_model::full(&chain.site);
            let mut g = SMatrix::<f64, 7, 3>::zeros();
            for &(f, axis) in outputs {
                for j in 0..c {
                    let direct = if j == f {
                        chain.derivative_weights[i]
                    } else {
                        0.0
                    };
                    g[(j, axis)] = direct - chain.value_weights[i] * a_full[(f, j)];
                }
            }
            g
        }

        /// The Jacobians of one navigator step from `old` to `new` with the residual drift `dn`:
        /// `ds' = Phi ds + Gamma ddn`.
        /// The Jacobians of one navigator step from `old` to `new` with the residual drift
        /// `dn`, `ds' = Phi ds + Gamma ddn`: `Phi` less its identity blocks (`I` on the
        /// attitude, the velocities and the positions), and `Gamma`.
        pub(super) fn step_jacobian(
            chain: &LinearChain,
            old: &NavState,
            new: &NavState,
            dn: &Vector3<f64>,
        ) -> (SMatrix<f64, STATE, STATE>, SMatrix<f64, STATE, 3>) {
            let p = &chain.nav;
            let h = p.dt;
            let k = 1.0 / p.radius;
            let tk = p.tan_lat * k;
            let i3 = Matrix3::identity();
            let w_en = Vector3::new(old.v_e * k, old.v_e * tk, -old.v_n * k);
            let a = -(p.u + w_en) * h;
            let b = (p.u + dn) * h;
            let q_nav = navigator::DeltaQuat::from_rotation_vector(&a);
            let q_body = navigator::DeltaQuat::from_rotation_vector(&b);
            let q_pre = q_nav.mul(&old.attitude.mul(&q_body));
            // R - I of the three turns.
            let d_nav = q_nav.matrix_minus_identity();
            let d_pre = q_pre.matrix_minus_identity();
            let d_new = new.attitude.matrix_minus_identity();
            let (ka, kb) = (a.cross_matrix(), b.cross_matrix());
            let j_l = i3 + ka * 0.5 + ka * ka / 6.0;
            let j_r = i3 - kb * 0.5 + kb * kb / 6.0;
            // T - I.
            let d_t = if p.yaw_reset {
                // The reset turns about Up by alpha, R_up = R_new R_pre^T, then holds v_up at
                // zero: T = Pr R_new R_pre^T, Pr = I + d_pr.
                let w = 1.0 + new.attitude.s;
                let v = new.attitude.v;
                let mut d_pr = Matrix3::zeros();
                d_pr[(UP, NORTH)] = v[EAST] / w;
                d_pr[(UP, UP)] = -1.0;
                d_pr[(UP, EAST)] = -v[NORTH] / w;
                let d_up = d_new + d_pre.transpose() + d_new * d_pre.transpose();
                d_pr + d_up + d_pr * d_up
            } else {
                Matrix3::zeros()
            };
            let t = i3 + d_t;
            // d w_en / d (v_n, v_e).
            let d_w = nalgebra::Matrix3x2::new(0.0, k, 0.0, tk, -k, 0.0);
            // a_pp = T R_nav, less I.
            let d_pp = d_t + d_nav + d_t * d_nav;
            let a_pv = -(t * j_l * d_w) * h;
            let b_p = t * (i3 + d_pre) * j_r * h;
            // Horizontal rows of d((E - I) e_up) = dphi x (E e_up).
            let tilt = |r: &Matrix3<f64>| -> Matrix2x3<f64> {
                let c = r.column(UP);
                Matrix2x3::new(0.0, c[EAST], -c[UP], c[UP], -c[NORTH], 0.0)
            };
            let (h0, h1) = (
                tilt(&(i3 + old.attitude.matrix_minus_identity())),
                tilt(&(i3 + d_new)),
            );
            let half_g_h = 0.5 * p.gravity * h;
            let w_up = 2.0 * p.u[UP] + old.v_e * tk;
            let v = Matrix2::new(0.0, -(w_up + old.v_e * tk), w_up, old.v_n * tk);
            let k_p = (h0 + h1 * (i3 + d_pp)) * half_g_h;
            // k_v = I + d_v.
            let d_v = h1 * a_pv * half_g_h + v * h;
            let k_d = h1 * b_p * half_g_h;
            let mut d_phi = SMatrix::<f64, STATE, STATE>::zeros();
            d_phi.fixed_view_mut::<3, 3>(0, 0).copy_from(&d_pp);
            d_phi.fixed_view_mut::<3, 2>(0, 3).copy_from(&a_pv);
            d_phi.fixed_view_mut::<2, 3>(3, 0).copy_from(&k_p);
            d_phi.fixed_view_mut::<2, 2>(3, 3).copy_from(&d_v);
            d_phi
                .fixed_view_mut::<2, 3>(5, 0)
                .copy_from(&(k_p * (0.5 * h)));
            d_phi
                .fixed_view_mut::<2, 2>(5, 3)
                .copy_from(&((Matrix2::identity() * 2.0 + d_v) * (0.5 * h)));
            let mut gamma = SMatrix::<f64, STATE, 3>::zeros();
            gamma.fixed_view_mut::<3, 3>(0, 0).copy_from(&b_p);
            gamma.fixed_view_mut::<2, 3>(3, 0).copy_from(&k_d);
            gamma
                .fixed_view_mut::<2, 3>(5, 0)
                .copy_from(&(k_d * (0.5 * h)));
            (d_phi, gamma)
        }

        /// `O^T` of the output map `dX = O ds`: rows = state, columns = the seven output errors
        /// `(v_e, eps_n, v_n, eps_e, r_n, r_e, eps_up)`.
        pub(super) fn observe(x: &NavState) -> SMatrix<f64, STATE, 7> {
            let j_inv = left_jacobian_inverse(&x.attitude.rotation_vector());
            let mut o = SMatrix::<f64, 7, STATE>::zeros();
            o[(0, 4)] = 1.0;
            o[(2, 3)] = 1.0;
            o[(4, 5)] = 1.0;
            o[(5, 6)] = 1.0;
            for (row, axis) in [(1, NORTH), (3, EAST), (6, UP)] {
                for j in 0..3 {
                    o[(row, j)] = j_inv[(axis, j)];
                }
            }
            o.transpose()
        }
    }
    /// The weights of `M(i)` by the dense Jacobians `Phi`, `Gamma` and the dense output map,
    /// `Lambda_(i-1) = Phi_i^T Lambda_i + O^T G_(i-1)`, as the module doc writes the step: the
    /// reference of the blocks ([`adjoint`]).
    fn dense_weights(chain: &LinearChain, k: usize, used: &GyroErrors) -> Vec<Matrix3<f64>> {
        let setup = PassSetup::new(chain, k, used).unwrap();
        let n = chain.steps;
        let mut states = vec![NavState::at_rest(setup.eps0)];
        for i in 0..n {
            let mut x = states[i];
            navigator::step(&chain.nav, &mut x, &setup.dn0);
            states.push(x);
        }
        let mut up_from_gyros = Matrix3::zeros();
        if chain.nav.yaw_reset {
            up_from_gyros[(UP, UP)] = 1.0 / n as f64;
        }
        let mut lambda = dense::observe(&states[n]) * dense::output_weight(chain, n);
        let mut out = vec![Matrix3::zeros(); n];
        for i in (1..=n).rev() {
            let (d_phi, gamma) =
                dense::step_jacobian(chain, &states[i - 1], &states[i], &setup.dn0);
            let y = (gamma.transpose() * lambda).transpose();
            lambda += d_phi.transpose() * lambda
                + dense::observe(&states[i - 1]) * dense::output_weight(chain, i - 1);
            out[i - 1] = setup.back * (y + up_from_gyros) * setup.gain;
        }
        out
    }

    /// Every mode of the chain: yaw reset or not, reference or sensor alignment.
    const MODES: [(bool, Alignment); 4] = [
        (true, Alignment::Reference),
        (false, Alignment::Reference),
        (true, Alignment::Sensors),
        (false, Alignment::Sensors),
    ];

    #[test]
    fn the_adjoint_by_blocks_is_the_dense_adjoint() {
        // Every sample's weight, in every mode, far from rest (first pass) and near it, on the
        // short run and on the paper's (60 000 samples, where rounding has the most steps to
        // add up): the blocks only reorder the arithmetic.
        let mut cases = Vec::new();
        for (yaw_reset, alignment) in MODES {
            let spec = short_spec(yaw_reset, alignment);
            cases.push((near_truth(&spec), spec.clone(), 6, 1e-13));
            cases.push((GyroErrors::zero(), spec, 1, 1e-13));
        }
        for (yaw_reset, alignment) in [(true, Alignment::Reference), (false, Alignment::Sensors)] {
            let mut spec = test_spec(600.0);
            (spec.yaw_reset, spec.alignment) = (yaw_reset, alignment);
            (spec.alignment_samples, spec.polynomial_degree) = (6000, 12);
            cases.push((GyroErrors::zero(), spec, 11, 1e-12));
        }
        for (used, spec, k, tolerance) in cases {
            let chain = LinearChain::new(&spec).unwrap();
            let w = chain.weights(Method::Paper, k, &used).unwrap();
            let dense = dense_weights(&chain, k, &used);
            let scale = dense.iter().map(|m| m.abs().max()).fold(0.0, f64::max);
            let worst = dense
                .iter()
                .zip(&w.autonomous)
                .map(|(a, b)| (a - b).abs().max())
                .fold(0.0, f64::max);
            assert!(
                worst <= tolerance * scale,
                "yaw_reset {}, {:?}, {} samples, k {k}: {:e}",
                spec.yaw_reset,
                spec.alignment,
                spec.autonomous_samples,
                worst / scale
            );
        }
    }

    #[test]
    fn adjoint_weights_are_the_impulse_responses_of_the_chain() {
        for (yaw_reset, alignment) in MODES {
            let spec = short_spec(yaw_reset, alignment);
            let chain = LinearChain::new(&spec).unwrap();
            for (used, k) in [(GyroErrors::zero(), 1), (near_truth(&spec), 6)] {
                let w = chain.weights(Method::Paper, k, &used).unwrap();
                let (imp, imp_align) = impulse_weights(&spec, k, &used, 1e-6);
                let scale = imp.iter().map(|m| m.abs().max()).fold(0.0, f64::max);
                let worst = imp
                    .iter()
                    .zip(&w.autonomous)
                    .map(|(a, b)| (a - b).abs().max())
                    .fold(0.0, f64::max);
                assert!(
                    worst <= 1e-7 * scale,
                    "yaw_reset {yaw_reset}, {alignment:?}, k {k}: {:e}",
                    worst / scale
                );
                // The covariance of the drift error from the impulse responses and the noise
                // covariance written out entry by entry, against the prediction's sums.
                for model in [
                    NoiseModel::white(),
                    crate::model::experiment::tests::colored(),
                ] {
                    let (sigma, dt, n) = (1e-7, spec.dt(), spec.autonomous_samples);
                    let dense = covariance::tests::dense_covariance(sigma, &model, dt, n);
                    let wi = covariance::tests::stacked(&imp);
                    let mut exact = &wi * dense * wi.transpose();
                    let taus = covariance::correlation_times(&[model]);
                    let mut got = CovarianceBasis::new(&w.autonomous, dt, &taus)
                        .covariance(sigma, &model)
                        .unwrap();
                    if let (Some(a), Some((m, na))) = (imp_align, w.alignment) {
                        let dense_a = covariance::tests::dense_covariance(sigma, &model, dt, na);
                        let wa = covariance::tests::stacked(&vec![a; na]);
                        exact += &wa * dense_a * wa.transpose();
                        got += CovarianceBasis::new(&vec![m; na], dt, &taus)
                            .covariance(sigma, &model)
                            .unwrap();
                    }
                    for c in 0..3 {
                        let rel = ((got[(c, c)] - exact[(c, c)]) / exact[(c, c)]).abs();
                        assert!(rel < 1e-6, "{model:?}, component {c}: {got} vs {exact}");
                    }
                    let scale = exact.abs().max();
                    assert!(
                        (got - Matrix3::from_fn(|r, c| exact[(r, c)])).abs().max() < 1e-6 * scale
                    );
                }
                match (imp_align, w.alignment) {
                    (None, None) => {}
                    (Some(a), Some((b, count))) => {
                        assert_eq!(count, spec.alignment_samples);
                        let s = a.abs().max();
                        assert!((a - b).abs().max() <= 1e-6 * s, "alignment: {a} vs {b}");
                    }
                    other => panic!("alignment weights: {other:?}"),
                }
            }
        }
    }
}
