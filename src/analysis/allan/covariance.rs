//! The covariance of Allan variance estimates at different averaging times, for a given noise
//! model: what makes the fitted parameters' intervals honest, since the estimates at neighbouring
//! averaging times share most of their data.
//!
//! Method. The estimate at cluster size `m` is `A = sum_j d_j^2 / (2 m^2 M)`, with
//! `d_j = S_{j+2m} - 2 S_{j+m} + S_j` the second difference of the phase `S` (the cumulative
//! sum of the rates, [`super::stream`]) over `M` starts `j`. For Gaussian noise (Isserlis),
//! `Cov(d_i^2, e_j^2) = 2 Cov(d_i, e_j)^2`, and with a deterministic part `mu` of the
//! differences (the rate ramp: `mu = R dt m^2`) a term `4 mu mu' Cov(d_i, e_j)` more. The
//! covariance of two differences is a sum over the nine pairs of their phase points of the
//! generalised covariance `G` of the phase (Matheron's intrinsic random functions; the
//! weights `1, -2, 1` annihilate constants and linear trends, so a `G` defined up to a polynomial
//! of degree 1 is enough, and processes with stationary second increments such as the rate random
//! walk have one):
//!
//! | term | `G(l)`, `l` in samples, phase in rad/s samples |
//! |---|---|
//! | white rate, N | `-(N^2/dt) abs(l) / 2` |
//! | quantization, Q | `(Q^2/dt^2) [l = 0]` (independent uniform rounding errors) |
//! | Gauss-Markov, sigma, Tc | `-sigma^2 D(l) / 2`, `D(l) = l (1+phi)/(1-phi) - 2 phi (1-phi^l)/(1-phi)^2`, `phi = e^{-dt/Tc}` |
//! | rate random walk, K | `(K^2 dt / 12) (abs(l)^3 - abs(l))` |
//!
//! These are the exactly discretised processes of [`crate::model::noise`]. The rounding errors
//! of quantization are not Gaussian: their fourth cumulant (`-1.2 var^2` for a uniform error)
//! adds a term of its own (`rounding_fourth_cumulant`). By stationarity the
//! double sum over starts is a single sum over the lag `k` between starts, weighted by the number
//! of start pairs at that lag. The summand is smooth between the 13 lags where a phase point of
//! one difference meets one of the other or the count of pairs bends; it is summed exactly near
//! those points and by 4-point Gauss-Legendre on pieces that double in length away from them
//! (relative error below 1e-4). Strided estimates count their start pairs per unit lag, and
//! segments are taken as independent.

use nalgebra::DMatrix;

use super::stream::ClusterPlan;
use super::theory::NoiseTerms;

/// The generalised covariance of the phase of a noise model, per lag in samples.
#[derive(Debug, Clone, Copy)]
struct Generalised {
    /// `-(N^2/dt) / 2`.
    white: f64,
    /// `K^2 dt / 12`.
    rrw: f64,
    /// Gauss-Markov variance sigma^2 (0 = absent), `1 - phi` and `dt / Tc`.
    gm_var: f64,
    gm_eps: f64,
    gm_x: f64,
    /// `Q^2 / dt^2` at lag 0.
    quant: f64,
}

impl Generalised {
    fn new(model: &NoiseTerms, dt: f64) -> Self {
        let gm = model.gm_sigma_rad_s > 0.0;
        let x = if gm { dt / model.gm_tau_s } else { 0.0 };
        Self {
            white: -0.5 * model.arw_rad_sqrt_s.powi(2) / dt,
            rrw: model.rrw_rad_s_sqrt_s.powi(2) * dt / 12.0,
            gm_var: if gm {
                model.gm_sigma_rad_s.powi(2)
            } else {
                0.0
            },
            gm_eps: -(-x).exp_m1(),
            gm_x: x,
            quant: (model.quantization_rad / dt).powi(2),
        }
    }

    /// The continuous part at (real) lag `l`.
    fn smooth(&self, l: f64) -> f64 {
        let a = l.abs();
        let mut g = self.white * a + self.rrw * (a * a * a - a);
        if self.gm_var > 0.0 {
            let e = self.gm_eps;
            let one_minus_phi_l = -(-a * self.gm_x).exp_m1();
            let d = a * (2.0 - e) / e - 2.0 * (1.0 - e) * one_minus_phi_l / (e * e);
            g -= 0.5 * self.gm_var * d;
        }
        g
    }
}

/// The nine (offset, weight) pairs of `Cov(d^{m1}_0, d^{m2}_k) = sum w G(k + offset)`.
fn offsets(m1: usize, m2: usize) -> [(i64, f64); 9] {
    const W: [f64; 3] = [1.0, -2.0, 1.0];
    let mut out = [(0i64, 0.0); 9];
    for p in 0..3 {
        for q in 0..3 {
            out[3 * p + q] = (q as i64 * m2 as i64 - p as i64 * m1 as i64, W[p] * W[q]);
        }
    }
    out
}

/// Sum over the integers `lo..=hi` of `f`, smooth there: exact sums of 4 points at each end, and
/// between them Gauss-Legendre integrals (of `f` over `[a - 1/2, b + 1/2]` for the integers
/// `a..=b`) on pieces doubling in length towards the middle.
fn sum_smooth(lo: i64, hi: i64, f: &impl Fn(f64) -> f64) -> f64 {
    const EXACT: i64 = 4;
    if hi < lo {
        return 0.0;
    }
    let exact = |a: i64, b: i64| (a..=b).map(|l| f(l as f64)).sum::<f64>();
    if hi - lo < 2 * EXACT {
        return exact(lo, hi);
    }
    let mut total = exact(lo, lo + EXACT - 1) + exact(hi - EXACT + 1, hi);
    let (mut a, mut b, mut len) = (lo + EXACT, hi - EXACT, EXACT);
    while b - a + 1 > 2 * len {
        total += gauss_legendre(a, a + len - 1, f) + gauss_legendre(b - len + 1, b, f);
        a += len;
        b -= len;
        len *= 2;
    }
    total + gauss_legendre(a, b, f)
}

/// `integral_{a-1/2}^{b+1/2} f`, 4-point Gauss-Legendre.
fn gauss_legendre(a: i64, b: i64, f: &impl Fn(f64) -> f64) -> f64 {
    const X: [f64; 4] = [
        -0.861_136_311_594_052_6,
        -0.339_981_043_584_856_3,
        0.339_981_043_584_856_3,
        0.861_136_311_594_052_6,
    ];
    const W: [f64; 4] = [
        0.347_854_845_137_453_9,
        0.652_145_154_862_546_1,
        0.652_145_154_862_546_1,
        0.347_854_845_137_453_9,
    ];
    let (lo, hi) = (a as f64 - 0.5, b as f64 + 0.5);
    let (mid, half) = ((lo + hi) / 2.0, (hi - lo) / 2.0);
    half * X
        .iter()
        .zip(W)
        .map(|(&x, w)| w * f(mid + half * x))
        .sum::<f64>()
}

/// One estimate's shape in one segment.
#[derive(Debug, Clone, Copy)]
struct Estimate {
    m: usize,
    stride: usize,
    starts: u64,
    /// The deterministic difference (rate ramp), rad/s samples.
    mu: f64,
}

/// The part of `Cov(sum d_i^2, sum e_j^2)` from the fourth cumulant of the rounding errors
/// (uniform: `kappa_4 = -1.2 var^2`, where a Gaussian has 0): `kappa_4 sum_l A_l B_l`, with
/// `A_l = sum_i a_il^2` the squared weights of rounding error `l` in the differences of the first
/// estimate (1, 4, 1 at its three phase points), so `sum_l A_l B_l` is a sum over the nine pairs
/// of phase points of the overlap of their positions (per the coarser stride).
fn rounding_fourth_cumulant(g: &Generalised, a: Estimate, b: Estimate) -> f64 {
    if g.quant == 0.0 {
        return 0.0;
    }
    const W2: [f64; 3] = [1.0, 4.0, 1.0];
    let kappa4 = -1.2 * g.quant * g.quant;
    let (span_a, span_b) = (
        a.starts as f64 * a.stride as f64,
        b.starts as f64 * b.stride as f64,
    );
    let mut sum = 0.0;
    for (p, wp) in W2.iter().enumerate() {
        for (q, wq) in W2.iter().enumerate() {
            let (lo_a, lo_b) = ((p * a.m) as f64, (q * b.m) as f64);
            let overlap = ((lo_a + span_a).min(lo_b + span_b) - lo_a.max(lo_b)).max(0.0);
            sum += wp * wq * overlap;
        }
    }
    kappa4 * sum / a.stride.max(b.stride) as f64
}

/// `Cov(sum d_i^2, sum e_j^2)` of two estimates in one segment.
fn pair_sum(g: &Generalised, a: Estimate, b: Estimate, gm_reach: i64) -> f64 {
    if a.starts == 0 || b.starts == 0 {
        return 0.0;
    }
    let grid = a.stride.min(b.stride) as i64;
    let (span_a, span_b) = (
        a.starts as i64 * a.stride as i64,
        b.starts as i64 * b.stride as i64,
    );
    let density = grid as f64 / (a.stride as f64 * b.stride as f64);
    let offs = offsets(a.m, b.m);
    let c = |k: f64, at_integer: bool| -> f64 {
        let mut s = 0.0;
        for &(o, w) in &offs {
            s += w * g.smooth(k + o as f64);
            if at_integer && g.quant != 0.0 && k + o as f64 == 0.0 {
                s += w * g.quant;
            }
        }
        s
    };
    // Number of start pairs (d at s, e at s + k) per unit lag.
    let pairs =
        |k: f64| ((span_a as f64).min(span_b as f64 - k) - (-k).max(0.0)).max(0.0) * density;
    let summand = |k: f64, at_integer: bool| {
        let n = pairs(k);
        if n == 0.0 {
            return 0.0;
        }
        let cv = c(k, at_integer);
        n * (2.0 * cv * cv + 4.0 * a.mu * b.mu * cv)
    };
    // The lags where the summand can be non-zero: the differences' windows overlap (plus the
    // Gauss-Markov tails), and some pair of starts is that far apart.
    let lo = (-(2 * b.m as i64) - gm_reach).max(-span_a + 1);
    let hi = (2 * a.m as i64 + gm_reach).min(span_b - 1);
    if lo > hi {
        return 0.0;
    }
    let mut breaks: Vec<i64> = offs.iter().map(|&(o, _)| -o).collect();
    breaks.extend([0, span_b - span_a, lo, hi]);
    // In units of the lag grid (every break is a multiple of it).
    let mut breaks: Vec<i64> = breaks
        .into_iter()
        .filter(|&k| k >= lo && k <= hi)
        .map(|k| k.div_euclid(grid))
        .collect();
    breaks.sort_unstable();
    breaks.dedup();
    let on_grid = |l: f64| summand(l * grid as f64, false);
    let mut total = rounding_fourth_cumulant(g, a, b);
    for (i, &l) in breaks.iter().enumerate() {
        total += summand((l * grid) as f64, true);
        if let Some(&next) = breaks.get(i + 1) {
            total += sum_smooth(l + 1, next - 1, &on_grid);
        }
    }
    total
}

/// The covariance matrix of the Allan variance estimates (rad^2/s^2)^2 at the averaging times
/// `plans` of a record with segments of `segments` samples at interval `dt` (s), under the noise
/// model `model`.
pub fn avar_covariance(
    model: &NoiseTerms,
    dt: f64,
    plans: &[ClusterPlan],
    segments: &[usize],
) -> DMatrix<f64> {
    let g = Generalised::new(model, dt);
    let gm_reach = if model.gm_sigma_rad_s > 0.0 {
        (36.0 * model.gm_tau_s / dt).ceil().min(1e15) as i64
    } else {
        0
    };
    let t = plans.len();
    let total_starts: Vec<f64> = plans
        .iter()
        .map(|p| segments.iter().map(|&n| p.starts(n)).sum::<u64>() as f64)
        .collect();
    let mut cov = DMatrix::zeros(t, t);
    for &n in segments {
        let est: Vec<Estimate> = plans
            .iter()
            .map(|p| Estimate {
                m: p.m,
                stride: p.stride,
                starts: p.starts(n),
                mu: model.rate_ramp_rad_s2 * dt * (p.m as f64).powi(2),
            })
            .collect();
        for i in 0..t {
            for j in i..t {
                let v = pair_sum(&g, est[i], est[j], gm_reach);
                cov[(i, j)] += v;
            }
        }
    }
    for i in 0..t {
        for j in i..t {
            let (mi, mj) = (plans[i].m as f64, plans[j].m as f64);
            let norm = 4.0 * mi * mi * mj * mj * total_starts[i] * total_starts[j];
            let v = if norm > 0.0 { cov[(i, j)] / norm } else { 0.0 };
            cov[(i, j)] = v;
            cov[(j, i)] = v;
        }
    }
    cov
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::analysis::allan::confidence::{NoiseType, edf_sp1065};
    use crate::analysis::allan::stream::{Accumulator, plan};
    use crate::analysis::allan::{TauSpacing, theory};
    use crate::model::noise::{GaussMarkov, GaussMarkovProcess, Quantizer, RandomWalk};
    use nalgebra::Vector3;
    use rand::SeedableRng;
    use rand_distr::{Distribution, StandardNormal};
    use rand_xoshiro::Xoshiro256PlusPlus;

    #[test]
    fn sum_smooth_is_the_sum_of_a_smooth_function() {
        let cubic = |x: f64| 1.0 + 0.3 * x - 1e-3 * x * x + 2e-9 * x * x * x;
        let exact: f64 = (-500..=40_000).map(|l| cubic(l as f64)).sum();
        let approx = sum_smooth(-500, 40_000, &cubic);
        assert!((approx / exact - 1.0).abs() < 1e-6, "{approx} {exact}");
        let decay = |x: f64| (-(x - 3.0).abs() / 50.0).exp();
        let exact: f64 = (3..=100_000).map(|l| decay(l as f64)).sum();
        let approx = sum_smooth(3, 100_000, &decay);
        assert!((approx / exact - 1.0).abs() < 1e-4, "{approx} {exact}");
        assert_eq!(sum_smooth(5, 4, &cubic), 0.0);
    }

    #[test]
    fn variance_matches_the_allan_variance_of_the_model() {
        // The diagonal's building block at lag 0: Var(d) = 2 m^2 AVAR for every term.
        let dt = 0.01;
        let model = NoiseTerms {
            quantization_rad: 1e-7,
            arw_rad_sqrt_s: 1e-6,
            gm_sigma_rad_s: 2e-6,
            gm_tau_s: 3.0,
            rrw_rad_s_sqrt_s: 1e-7,
            rate_ramp_rad_s2: 0.0,
        };
        let g = Generalised::new(&model, dt);
        for m in [1usize, 3, 40, 1000] {
            let var_d: f64 = offsets(m, m)
                .iter()
                .map(|&(o, w)| w * (g.smooth(o as f64) + if o == 0 { g.quant } else { 0.0 }))
                .sum();
            let tau = m as f64 * dt;
            let phi = (-dt / model.gm_tau_s).exp();
            // The sampled processes: white and quantization exact, the walk with its sampling
            // term, the Gauss-Markov from its autocovariance.
            let avar = theory::white(model.arw_rad_sqrt_s, tau)
                + theory::quantization(model.quantization_rad, tau)
                + theory::rate_random_walk(model.rrw_rad_s_sqrt_s, tau)
                + model.rrw_rad_s_sqrt_s.powi(2) * dt * dt / (6.0 * tau)
                + crate::analysis::allan::avar_from_autocovariance(m, |j| {
                    model.gm_sigma_rad_s.powi(2) * phi.powi(j as i32)
                });
            let from_g = var_d / (2.0 * (m as f64).powi(2));
            assert!((from_g / avar - 1.0).abs() < 1e-9, "m {m}: {from_g} {avar}");
        }
    }

    #[test]
    fn white_noise_edf_agrees_with_sp1065() {
        // Howe's white-FM formula is an approximation of this exact variance (a few % at most).
        let dt = 1.0;
        let model = NoiseTerms {
            arw_rad_sqrt_s: 1.0,
            ..Default::default()
        };
        let n = 10_000;
        let plans = plan(n, TauSpacing::Octave);
        let cov = avar_covariance(&model, dt, &plans, &[n]);
        for (i, p) in plans.iter().enumerate() {
            if p.m > n / 10 {
                continue;
            }
            let a = model.avar(p.m as f64 * dt);
            let edf_exact = 2.0 * a * a / cov[(i, i)];
            let edf = edf_sp1065(n as f64 + 1.0, p.m as f64, NoiseType::WhiteFm).unwrap();
            assert!(
                (edf_exact / edf - 1.0).abs() < 0.05,
                "m {}: exact {edf_exact} sp1065 {edf}",
                p.m
            );
        }
        // Random-walk FM: Howe's formula within 10 % (it is coarser there).
        let model = NoiseTerms {
            rrw_rad_s_sqrt_s: 1.0,
            ..Default::default()
        };
        let cov = avar_covariance(&model, dt, &plans, &[n]);
        for (i, p) in plans.iter().enumerate() {
            if p.m < 4 || p.m > n / 10 {
                continue;
            }
            let a = model.avar(p.m as f64) + 1.0 / (6.0 * p.m as f64);
            let edf_exact = 2.0 * a * a / cov[(i, i)];
            let edf = edf_sp1065(n as f64 + 1.0, p.m as f64, NoiseType::RandomWalkFm).unwrap();
            assert!(
                (edf_exact / edf - 1.0).abs() < 0.1,
                "m {}: exact {edf_exact} sp1065 {edf}",
                p.m
            );
        }
    }

    /// The covariance matrix against the empirical one of many simulated records: each entry
    /// within 5 of its standard errors (the standard error of an empirical covariance from
    /// `reps` records, by the Gaussian formula).
    fn check_against_simulation(model: NoiseTerms, dt: f64, n: usize, reps: usize, seed: u64) {
        let plans: Vec<_> = plan(n, TauSpacing::Octave)
            .into_iter()
            .filter(|p| p.m * 6 < n)
            .collect();
        let cov = avar_covariance(&model, dt, &plans, &[n]);
        let mut rng = Xoshiro256PlusPlus::seed_from_u64(seed);
        let gm = GaussMarkov {
            sigma_rad_s: [model.gm_sigma_rad_s; 3],
            tau_s: [model.gm_tau_s.max(1e-9); 3],
        };
        let mut samples: Vec<Vec<f64>> = Vec::new();
        for r in 0..reps {
            let mut g = GaussMarkovProcess::new(
                &gm,
                dt,
                Xoshiro256PlusPlus::seed_from_u64(seed * 1000 + r as u64),
            );
            let mut w = RandomWalk::new(
                &[model.rrw_rad_s_sqrt_s; 3],
                dt,
                Xoshiro256PlusPlus::seed_from_u64(seed * 1000 + r as u64 + 500_000),
            );
            let sigma = model.arw_rad_sqrt_s / dt.sqrt();
            let mut quantizer = (model.quantization_rad > 0.0).then(|| {
                Quantizer::new(
                    &[model.quantization_rad; 3],
                    dt,
                    &mut Xoshiro256PlusPlus::seed_from_u64(r as u64),
                )
            });
            let mut acc: Vec<Accumulator> = (0..3).map(|_| Accumulator::new(&plans)).collect();
            let mut ys: [Vec<f64>; 3] = Default::default();
            for k in 0..n {
                let white = Vector3::from_fn(|_, _| StandardNormal.sample(&mut rng)) * sigma;
                let mut v =
                    white + w.sample() + Vector3::repeat(model.rate_ramp_rad_s2 * dt * k as f64);
                if model.gm_sigma_rad_s > 0.0 {
                    v += g.sample();
                }
                if let Some(q) = quantizer.as_mut() {
                    // The fogcal quantizer on the full rate (a constant true rate 0.3 + noise).
                    v += q.error(&(Vector3::repeat(0.3) + v));
                }
                for i in 0..3 {
                    ys[i].push(v[i]);
                }
            }
            for i in 0..3 {
                acc[i].push(&ys[i]);
            }
            for a in acc {
                samples.push(a.finish().iter().map(|s| s.avar()).collect());
            }
        }
        let t = plans.len();
        let count = samples.len() as f64;
        let mean: Vec<f64> = (0..t)
            .map(|i| samples.iter().map(|s| s[i]).sum::<f64>() / count)
            .collect();
        for i in 0..t {
            for j in i..t {
                let emp = samples
                    .iter()
                    .map(|s| (s[i] - mean[i]) * (s[j] - mean[j]))
                    .sum::<f64>()
                    / (count - 1.0);
                let se = ((cov[(i, i)] * cov[(j, j)] + cov[(i, j)].powi(2)) / count).sqrt();
                assert!(
                    (emp - cov[(i, j)]).abs() < 5.0 * se,
                    "m {} x m {}: empirical {emp:.4e}, model {:.4e} (se {se:.2e})",
                    plans[i].m,
                    plans[j].m,
                    cov[(i, j)]
                );
            }
        }
    }

    /// Quantization alone, from independent uniform rounding errors: the variance of the
    /// estimates needs the fourth cumulant (the Gaussian formula is 7 % high at m = 1).
    #[test]
    fn quantization_variance_counts_the_uniform_fourth_cumulant() {
        use rand::RngExt;
        let (dt, q, n, reps) = (1.0, 1.0, 2000, 4000);
        let model = NoiseTerms {
            quantization_rad: q,
            ..Default::default()
        };
        let plans: Vec<_> = plan(n, TauSpacing::Octave).into_iter().take(4).collect();
        let cov = avar_covariance(&model, dt, &plans, &[n]);
        let mut rng = Xoshiro256PlusPlus::seed_from_u64(5);
        let quantum = q * 12f64.sqrt();
        let mut estimates: Vec<Vec<f64>> = Vec::new();
        for _ in 0..reps {
            let u: Vec<f64> = (0..=n).map(|_| quantum * rng.random::<f64>()).collect();
            let rates: Vec<f64> = u.windows(2).map(|w| (w[0] - w[1]) / dt).collect();
            let mut acc = Accumulator::new(&plans);
            acc.push(&rates);
            estimates.push(acc.finish().iter().map(|s| s.avar()).collect());
        }
        for (i, p) in plans.iter().enumerate() {
            let mean = estimates.iter().map(|e| e[i]).sum::<f64>() / reps as f64;
            let var =
                estimates.iter().map(|e| (e[i] - mean).powi(2)).sum::<f64>() / (reps as f64 - 1.0);
            let se = var * (2.0 / reps as f64).sqrt();
            assert!(
                (var - cov[(i, i)]).abs() < 4.0 * se,
                "m {}: empirical {var:.4e}, model {:.4e}",
                p.m,
                cov[(i, i)]
            );
            assert!(
                (mean / model.avar(p.m as f64) - 1.0).abs() < 0.01,
                "m {}: mean {mean}",
                p.m
            );
        }
        // Without the cumulant the model would be off at m = 1 by more than the test's tolerance.
        let gaussian = cov[(0, 0)]
            - rounding_fourth_cumulant(
                &Generalised::new(&model, dt),
                Estimate {
                    m: 1,
                    stride: 1,
                    starts: plans[0].starts(n),
                    mu: 0.0,
                },
                Estimate {
                    m: 1,
                    stride: 1,
                    starts: plans[0].starts(n),
                    mu: 0.0,
                },
            ) / (4.0 * (plans[0].starts(n) as f64).powi(2));
        assert!(gaussian / cov[(0, 0)] > 1.05, "{gaussian} {}", cov[(0, 0)]);
    }

    #[test]
    fn covariance_matches_simulated_records() {
        // White + Gauss-Markov + rate random walk: every pair of averaging times.
        let model = NoiseTerms {
            arw_rad_sqrt_s: 1.0,
            gm_sigma_rad_s: 0.3,
            gm_tau_s: 20.0,
            rrw_rad_s_sqrt_s: 0.02,
            ..Default::default()
        };
        check_against_simulation(model, 1.0, 3000, 700, 1);
        // White noise and a rate ramp (the deterministic part's cross term).
        let ramp = NoiseTerms {
            arw_rad_sqrt_s: 1.0,
            rate_ramp_rad_s2: 2e-4,
            ..Default::default()
        };
        check_against_simulation(ramp, 1.0, 3000, 700, 2);
        // White noise and fogcal's quantizer, its quantum 0.84 of the per-sample white angle
        // noise (as in the round trip of tests/allan.rs): the rounding errors are independent
        // and uniform enough for the model.
        let quantized = NoiseTerms {
            arw_rad_sqrt_s: 1.0,
            quantization_rad: 0.84 / 12f64.sqrt(),
            ..Default::default()
        };
        check_against_simulation(quantized, 1.0, 3000, 1500, 3);
    }
}
