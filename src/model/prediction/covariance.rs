//! The covariance of a weighted sum of gyro noise samples, `e = sum_i M(i) n(i)` (`M(i)` 3x3,
//! `n(i)` the noise of sample `i = 1..=N` in body axes), under the noise models of
//! [`crate::model::noise`], by exact `O(N)` recursions and without drawing a random number.
//!
//! With `m_a(i) = M(i) e_a` (the weight of body axis `a`), the noise covariance of each process
//! gives one term of `Cov(e) = sum_ij M(i) Cov(n(i), n(j)) M(j)^T`:
//!
//! | process | `Cov(n_a(i), n_b(j))` | term | recursion |
//! |---|---|---|---|
//! | white, std `sigma`, correlation `R = L L^T` | `sigma^2 R_ab [i = j]` | `sigma^2 sum_ab R_ab W_ab`, `W_ab = sum_i m_a(i) m_b(i)^T` | one sum |
//! | bias instability (Gauss-Markov, std `s_a`, time `tau_a`) | `s_a^2 phi_a^abs(i-j) [a = b]`, `phi = exp(-dt/tau)` | `s_a^2 sum_ij phi^abs(i-j) m_a(i) m_a(j)^T` | `h(i) = phi h(i-1) + m_a(i)`, sum of `m h^T + h m^T - m m^T` |
//! | rate random walk `K_a` | `K_a^2 dt min(i, j) [a = b]` | `K_a^2 dt sum_m T_a(m) T_a(m)^T`, `T_a(m) = sum_(i >= m) m_a(i)` | tail sums |
//! | quantization `Q_a` | `(Q_a/dt)^2 (2 [i = j] - [abs(i-j) = 1]) [a = b]` | `(Q_a/dt)^2 sum_(j=0..N) D_a(j) D_a(j)^T`, `D_a(j) = m_a(j+1) - m_a(j)`, `m_a(0) = m_a(N+1) = 0` | differences |
//!
//! The first three are the generators' own statistics (exact discretisations: the Gauss-Markov
//! process starts stationary, the walk at zero and each sample is the walk after its step). The
//! quantization error of sample `i` is `(a(i-1) - a(i)) / dt` with `a` the angle left in the
//! accumulator ([`crate::model::noise::Quantizer`]); it is modelled as **white angle noise**: the
//! `a(j)` independent with variance `Q^2` (uniform over one quantum `S = sqrt(12) Q`). That is
//! the random-rounding regime, exact for the first and last remainders once the accumulated
//! noise of a run exceeds a quantum; for smooth weights only those two terms matter, the interior
//! differences adding `O(1/N)` of them.
//!
//! The processes are independent of each other, so their terms add. A [`CovarianceBasis`] holds
//! the sums of one weight sequence for unit parameters, so that one pass over the weights serves
//! every noise level and noise model of a sweep.

use nalgebra::Matrix3;

use super::matrix::{self, M3};
use crate::model::lanes::Lanes;
use crate::model::noise::NoiseModel;

/// The noise-model-independent sums of one weight sequence (see the module doc).
#[derive(Debug, Clone, PartialEq)]
pub struct CovarianceBasis {
    dt: f64,
    /// `W_ab`, row `a`, column `b`.
    white: [[Matrix3<f64>; 3]; 3],
    /// `sum_m T_a(m) T_a(m)^T`, per axis.
    walk: [Matrix3<f64>; 3],
    /// `sum_j D_a(j) D_a(j)^T`, per axis.
    steps: [Matrix3<f64>; 3],
    /// `(axis, tau_s, sum_ij phi^abs(i-j) m_a(i) m_a(j)^T)` for every prepared correlation time.
    markov: Vec<(usize, f64, Matrix3<f64>)>,
}

/// A noise model asks for a bias-instability correlation time the basis was not built with.
#[derive(Debug, Clone, Copy, PartialEq, thiserror::Error)]
#[error(
    "no sums for the bias-instability correlation time {tau_s} s of axis {axis}: build the basis with correlation_times() of every noise model it serves"
)]
pub struct MissingCorrelationTime {
    /// Body axis, 0-based.
    pub axis: usize,
    /// The correlation time asked for, s.
    pub tau_s: f64,
}

/// The distinct bias-instability correlation times of `models`, per axis: what
/// [`CovarianceBasis::new`] needs to serve them.
pub fn correlation_times(models: &[NoiseModel]) -> Vec<(usize, f64)> {
    let mut out: Vec<(usize, f64)> = Vec::new();
    for m in models {
        if let Some(gm) = &m.bias_instability {
            for (axis, &tau) in gm.tau_s.iter().enumerate() {
                if gm.sigma_rad_s[axis] != 0.0 && !out.contains(&(axis, tau)) {
                    out.push((axis, tau));
                }
            }
        }
    }
    out
}

impl CovarianceBasis {
    /// The sums of `weights` (`M(1)..M(N)`, sample interval `dt` s) for the correlation times
    /// `taus` (`(axis, tau_s)`, from [`correlation_times`]).
    pub fn new(weights: &[Matrix3<f64>], dt: f64, taus: &[(usize, f64)]) -> Self {
        let mut sums = PairSums::new(1, dt, taus);
        for m in weights.iter().rev() {
            sums.push(std::slice::from_ref(m));
        }
        sums.finish().pop().expect("one pair")
    }

    /// `Cov(sum_i M(i) n(i))` for white noise of per-sample std `sigma_rad_s` and the processes
    /// of `model` (SI units); for the sums of a pair of sequences `(A, B)`,
    /// `Cov(sum_i A(i) n(i), sum_j B(j) n(j))`.
    pub fn covariance(
        &self,
        sigma_rad_s: f64,
        model: &NoiseModel,
    ) -> Result<Matrix3<f64>, MissingCorrelationTime> {
        let r = model
            .white_cholesky
            .map_or(Matrix3::identity(), |l| l * l.transpose());
        let mut cov = Matrix3::zeros();
        for a in 0..3 {
            for b in 0..3 {
                cov += self.white[a][b] * (r[(a, b)] * sigma_rad_s * sigma_rad_s);
            }
        }
        if let Some(gm) = &model.bias_instability {
            for a in 0..3 {
                let s = gm.sigma_rad_s[a];
                if s == 0.0 {
                    continue;
                }
                let tau = gm.tau_s[a];
                let (_, _, sums) = self
                    .markov
                    .iter()
                    .find(|(axis, t, _)| *axis == a && *t == tau)
                    .ok_or(MissingCorrelationTime {
                        axis: a,
                        tau_s: tau,
                    })?;
                cov += sums * (s * s);
            }
        }
        if let Some(k) = &model.rate_random_walk {
            for (a, k) in k.iter().enumerate() {
                cov += self.walk[a] * (k * k * self.dt);
            }
        }
        if let Some(q) = &model.quantization_rad {
            for (a, q) in q.iter().enumerate() {
                cov += self.steps[a] * (q * q / (self.dt * self.dt));
            }
        }
        Ok(cov)
    }
}

/// The [`CovarianceBasis`] of every pair `(r, s)`, `r <= s`, of several weight sequences of the
/// same samples (the passes of one orientation: the same record feeds every pass), accumulated
/// sample by sample from the last sample to the first, so that no sequence is stored. For a
/// pair, `W_ab = sum_i a_a(i) b_b(i)^T`, the walk and quantization sums take the products of
/// the two sequences' tail sums and differences, and the Gauss-Markov sum is
/// `sum_i a(i) h_b(i)^T + h_a(i) b(i)^T - a(i) b(i)^T` with `h(i) = phi h(i+1) + m(i)` (the
/// kernel `phi^abs(i-j)` is symmetric, so the backward recursion gives the same sums).
///
/// One lane of `LaneSums`, which the prediction's backward pass fills for several
/// orientations at once.
#[derive(Debug, Clone)]
pub struct PairSums {
    sums: LaneSums<f64>,
    samples: Vec<M3<f64>>,
}

impl PairSums {
    /// Sums for `count` sequences.
    pub fn new(count: usize, dt: f64, taus: &[(usize, f64)]) -> Self {
        Self {
            sums: LaneSums::new(count, dt, taus),
            samples: vec![matrix::zeros(); count],
        }
    }

    /// The index of pair `(r, s)`, `r <= s`, in [`Self::finish`]'s list: `(0, 0), (0, 1), ...,
    /// (0, n-1), (1, 1), ...`.
    pub fn pair_index(count: usize, r: usize, s: usize) -> usize {
        debug_assert!(r <= s && s < count);
        r * count - r * (r.saturating_sub(1)) / 2 + (s - r)
    }

    /// Sample `i` of every sequence, `m[r] = M_r(i)`, for `i = N, N-1, ..., 1` in turn.
    pub fn push(&mut self, m: &[Matrix3<f64>]) {
        assert_eq!(m.len(), self.samples.len(), "one weight per sequence");
        for (x, m) in self.samples.iter_mut().zip(m) {
            *x = matrix::splat(m);
        }
        self.sums.push(&self.samples);
    }

    /// The sums of every pair, in [`Self::pair_index`] order.
    pub fn finish(self) -> Vec<CovarianceBasis> {
        let (mut pairs, _) = self.sums.finish();
        pairs.swap_remove(0)
    }
}

/// [`PairSums`] in vector lanes: lane `l` holds the sums of its own sequences (one orientation
/// per lane in the backward pass), with the same operations in every lane as one
/// [`PairSums`]. The sums of a sequence with itself are symmetric (`W_ab = W_ba^T`, the walk,
/// quantization and Gauss-Markov sums): of those, one triangle is accumulated and mirrored in
/// [`Self::finish`] (the products commute, so the mirror has the bits of the full sum).
#[derive(Debug, Clone)]
pub(crate) struct LaneSums<V: Lanes> {
    dt: f64,
    taus: Vec<(usize, f64)>,
    phis: Vec<V>,
    /// Per sequence: the tail sums (column `a`: `T_a`).
    tails: Vec<M3<V>>,
    /// Per sequence: the previous (later) sample, `M(i + 1)`, and the difference `M(i + 1) -
    /// M(i)`.
    previous: Vec<M3<V>>,
    diff: Vec<M3<V>>,
    /// Per sequence and correlation time: `h(i)`.
    markov: Vec<Vec<[V; 3]>>,
    pairs: Vec<LanePair<V>>,
}

/// The sums of one pair `(r, s)` in lanes.
#[derive(Debug, Clone)]
struct LanePair<V: Lanes> {
    /// `r == s`: only the upper triangle is accumulated.
    same: bool,
    /// `sum_i a_a(i)_c b_b(i)_d` at `[3 a + c][3 b + d]` (the column-major vectors of the
    /// weights).
    white: [[V; 9]; 9],
    /// Per axis `a`: `sum_m T_ra(m) T_sa(m)^T`, `sum_j D_ra(j) D_sa(j)^T`.
    walk: [M3<V>; 3],
    steps: [M3<V>; 3],
    /// Per correlation time.
    markov: Vec<M3<V>>,
}

impl<V: Lanes> LaneSums<V> {
    /// Sums for `count` sequences per lane.
    pub(crate) fn new(count: usize, dt: f64, taus: &[(usize, f64)]) -> Self {
        let mut pairs = Vec::with_capacity(count * (count + 1) / 2);
        for r in 0..count {
            for s in r..count {
                pairs.push(LanePair {
                    same: r == s,
                    white: [[V::splat(0.0); 9]; 9],
                    walk: [matrix::zeros(); 3],
                    steps: [matrix::zeros(); 3],
                    markov: vec![matrix::zeros(); taus.len()],
                });
            }
        }
        Self {
            dt,
            taus: taus.to_vec(),
            phis: taus
                .iter()
                .map(|&(_, t)| V::splat((-dt / t).exp()))
                .collect(),
            tails: vec![matrix::zeros(); count],
            previous: vec![matrix::zeros(); count],
            diff: vec![matrix::zeros(); count],
            markov: vec![vec![[V::splat(0.0); 3]; taus.len()]; count],
            pairs,
        }
    }

    /// Sample `i` of every sequence, `m[r] = M_r(i)`, for `i = N, N-1, ..., 1` in turn.
    #[inline(always)]
    pub(crate) fn push(&mut self, m: &[M3<V>]) {
        let count = self.tails.len();
        for (r, mr) in m.iter().enumerate().take(count) {
            self.tails[r] = matrix::add(&self.tails[r], mr);
            self.diff[r] = matrix::sub(&self.previous[r], mr);
            self.previous[r] = *mr;
            for (t, &(a, _)) in self.taus.iter().enumerate() {
                let h = &mut self.markov[r][t];
                for c in 0..3 {
                    h[c] = h[c] * self.phis[t] + mr[c][a];
                }
            }
        }
        let mut index = 0;
        for r in 0..count {
            for s in r..count {
                let p = &mut self.pairs[index];
                index += 1;
                let (ms, mr) = ((&m[r], &m[s]), (&self.tails[r], &self.tails[s]));
                let (d, h) = (
                    (&self.diff[r], &self.diff[s]),
                    (&self.markov[r], &self.markov[s]),
                );
                // The same sequence twice: the upper triangles (a constant, so that each case
                // compiles to straight-line code).
                if p.same {
                    p.push::<true>(ms, mr, d, h, &self.taus);
                } else {
                    p.push::<false>(ms, mr, d, h, &self.taus);
                }
            }
        }
    }

    /// Per lane: the sums of every pair, in [`PairSums::pair_index`] order, and each
    /// sequence's total `sum_i M(i)`.
    pub(crate) fn finish(mut self) -> (Vec<Vec<CovarianceBasis>>, Vec<Vec<Matrix3<f64>>>) {
        // The first difference, M(1) - M(0) with M(0) = 0.
        let count = self.tails.len();
        let mut index = 0;
        for r in 0..count {
            for s in r..count {
                let p = &mut self.pairs[index];
                for a in 0..3 {
                    outer_column(
                        &mut p.steps[a],
                        &self.previous[r],
                        &self.previous[s],
                        a,
                        p.same,
                    );
                }
                index += 1;
            }
        }
        let pairs = (0..V::N)
            .map(|l| {
                self.pairs
                    .iter()
                    .map(|p| {
                        // The entry [j][k] of a pair's sum, from the triangle where it is kept.
                        let sym =
                            |j: usize, k: usize| if p.same && k < j { (k, j) } else { (j, k) };
                        let at3 = |m: &M3<V>, c: usize, d: usize| {
                            let (c, d) = sym(c, d);
                            m[c][d].lane(l)
                        };
                        CovarianceBasis {
                            dt: self.dt,
                            white: std::array::from_fn(|a| {
                                std::array::from_fn(|b| {
                                    Matrix3::from_fn(|c, d| {
                                        let (j, k) = sym(3 * a + c, 3 * b + d);
                                        p.white[j][k].lane(l)
                                    })
                                })
                            }),
                            walk: p.walk.map(|m| Matrix3::from_fn(|c, d| at3(&m, c, d))),
                            steps: p.steps.map(|m| Matrix3::from_fn(|c, d| at3(&m, c, d))),
                            markov: self
                                .taus
                                .iter()
                                .zip(&p.markov)
                                .map(|(&(a, t), m)| (a, t, Matrix3::from_fn(|c, d| at3(m, c, d))))
                                .collect(),
                        }
                    })
                    .collect()
            })
            .collect();
        let totals = (0..V::N)
            .map(|l| self.tails.iter().map(|t| matrix::lane(t, l)).collect())
            .collect();
        (pairs, totals)
    }
}

impl<V: Lanes> LanePair<V> {
    /// One sample of the pair: the weights `m`, tail sums `t`, differences `d` and Gauss-Markov
    /// recursions `h` of the two sequences; only the upper triangles if `UPPER`.
    #[inline(always)]
    #[allow(clippy::type_complexity)]
    fn push<const UPPER: bool>(
        &mut self,
        m: (&M3<V>, &M3<V>),
        t: (&M3<V>, &M3<V>),
        d: (&M3<V>, &M3<V>),
        h: (&Vec<[V; 3]>, &Vec<[V; 3]>),
        taus: &[(usize, f64)],
    ) {
        // The column-major vectors of the two weights.
        let (x, y) = (column_major(m.0), column_major(m.1));
        for (j, row) in self.white.iter_mut().enumerate() {
            let first = if UPPER { j } else { 0 };
            for (k, w) in row.iter_mut().enumerate().skip(first) {
                *w = *w + x[j] * y[k];
            }
        }
        for a in 0..3 {
            outer_column(&mut self.walk[a], t.0, t.1, a, UPPER);
            outer_column(&mut self.steps[a], d.0, d.1, a, UPPER);
        }
        for (tau, &(a, _)) in taus.iter().enumerate() {
            let (ha, hb) = (&h.0[tau], &h.1[tau]);
            let sum = &mut self.markov[tau];
            for c in 0..3 {
                let first = if UPPER { c } else { 0 };
                for e in first..3 {
                    let (ma, mb) = (m.0[c][a], m.1[e][a]);
                    sum[c][e] = sum[c][e] + ((ma * hb[e] + ha[c] * mb) - ma * mb);
                }
            }
        }
    }
}

/// `vec(M)`, column by column: `x[3 a + c] = M[c][a]`.
#[inline(always)]
fn column_major<V: Lanes>(m: &M3<V>) -> [V; 9] {
    [
        m[0][0], m[1][0], m[2][0], m[0][1], m[1][1], m[2][1], m[0][2], m[1][2], m[2][2],
    ]
}

/// `sum += x_a y_a^T` for the columns `a` of `x` and `y` (the upper triangle if `upper`).
#[inline(always)]
fn outer_column<V: Lanes>(sum: &mut M3<V>, x: &M3<V>, y: &M3<V>, a: usize, upper: bool) {
    for c in 0..3 {
        let first = if upper { c } else { 0 };
        for d in first..3 {
            sum[c][d] = sum[c][d] + x[c][a] * y[d][a];
        }
    }
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;
    use nalgebra::DMatrix;

    use crate::model::experiment::tests::colored;
    use crate::model::noise::GaussMarkov;

    /// The covariance of `n` samples of gyro noise (3n x 3n, index `3 i + a` for sample `i + 1`
    /// and body axis `a`), written from the definitions of the noise models, entry by entry.
    pub(crate) fn dense_covariance(sigma: f64, m: &NoiseModel, dt: f64, n: usize) -> DMatrix<f64> {
        let r = m
            .white_cholesky
            .map_or(Matrix3::identity(), |l| l * l.transpose());
        DMatrix::from_fn(3 * n, 3 * n, |p, q| {
            let (i, a, j, b) = (p / 3, p % 3, q / 3, q % 3);
            let mut c = if i == j {
                sigma * sigma * r[(a, b)]
            } else {
                0.0
            };
            if a == b {
                if let Some(g) = &m.bias_instability {
                    let lag = i.abs_diff(j) as f64;
                    c += g.sigma_rad_s[a].powi(2) * (-lag * dt / g.tau_s[a]).exp();
                }
                if let Some(k) = &m.rate_random_walk {
                    c += k[a] * k[a] * dt * (i.min(j) + 1) as f64;
                }
                if let Some(qz) = &m.quantization_rad {
                    let s = (qz[a] / dt).powi(2);
                    c += match i.abs_diff(j) {
                        0 => 2.0 * s,
                        1 => -s,
                        _ => 0.0,
                    };
                }
            }
            c
        })
    }

    /// `W` (3 x 3n) of a weight sequence.
    pub(crate) fn stacked(weights: &[Matrix3<f64>]) -> DMatrix<f64> {
        DMatrix::from_fn(3, 3 * weights.len(), |c, q| weights[q / 3][(c, q % 3)])
    }

    fn weights(n: usize, seed: f64) -> Vec<Matrix3<f64>> {
        (0..n)
            .map(|i| {
                let t = i as f64 / n as f64;
                Matrix3::from_fn(|r, c| {
                    ((seed + 3.0 * r as f64 + c as f64) * (1.0 + 7.0 * t)).sin() / n as f64
                })
            })
            .collect()
    }

    fn models() -> Vec<NoiseModel> {
        let all = colored();
        vec![
            NoiseModel::white(),
            NoiseModel {
                white_cholesky: all.white_cholesky,
                ..NoiseModel::white()
            },
            NoiseModel {
                bias_instability: Some(GaussMarkov {
                    sigma_rad_s: [1e-7, 2e-7, 3e-7],
                    tau_s: [0.5, 2.0, 30.0],
                }),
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
        ]
    }

    #[test]
    fn sums_give_the_covariance_of_the_dense_definition() {
        let (n, dt, sigma) = (150, 0.1, 1e-7);
        let (a, b) = (weights(n, 0.3), weights(n, 1.7));
        let ms = models();
        let taus = correlation_times(&ms);
        let mut pairs = PairSums::new(2, dt, &taus);
        for i in (0..n).rev() {
            pairs.push(&[a[i], b[i]]);
        }
        let pairs = pairs.finish();
        let single = CovarianceBasis::new(&a, dt, &taus);
        for m in &ms {
            let sigma_n = dense_covariance(sigma, m, dt, n);
            let (wa, wb) = (stacked(&a), stacked(&b));
            for (sums, exact) in [
                (&single, &wa * &sigma_n * wa.transpose()),
                (
                    &pairs[PairSums::pair_index(2, 0, 0)],
                    &wa * &sigma_n * wa.transpose(),
                ),
                (
                    &pairs[PairSums::pair_index(2, 0, 1)],
                    &wa * &sigma_n * wb.transpose(),
                ),
                (
                    &pairs[PairSums::pair_index(2, 1, 1)],
                    &wb * &sigma_n * wb.transpose(),
                ),
            ] {
                let got = sums.covariance(sigma, m).unwrap();
                let scale = exact.abs().max();
                for r in 0..3 {
                    for c in 0..3 {
                        let d = (got[(r, c)] - exact[(r, c)]).abs();
                        assert!(d <= 1e-12 * scale, "{m:?} [{r}{c}]: {got} vs {exact}");
                    }
                }
            }
        }
        // A correlation time it was not built with is an error, not a silent zero.
        let other = NoiseModel {
            bias_instability: Some(GaussMarkov {
                sigma_rad_s: [1e-7; 3],
                tau_s: [7.0; 3],
            }),
            ..NoiseModel::white()
        };
        assert_eq!(
            single.covariance(sigma, &other).unwrap_err(),
            MissingCorrelationTime {
                axis: 0,
                tau_s: 7.0
            }
        );
    }

    #[test]
    fn pair_index_enumerates_the_pairs_in_order() {
        let n = 4;
        let mut k = 0;
        for r in 0..n {
            for s in r..n {
                assert_eq!(PairSums::pair_index(n, r, s), k);
                k += 1;
            }
        }
        assert_eq!(k, n * (n + 1) / 2);
    }
}
