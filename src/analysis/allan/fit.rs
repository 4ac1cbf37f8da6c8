//! The noise parameters of one gyro axis, fitted to its Allan variance, with 68 % intervals.
//!
//! Model: `AVAR(tau) = 3 Q^2 / tau^2 + N^2 / tau + sigma^2 g(tau / Tc) + K^2 tau / 3 + R^2 tau^2 / 2`
//! ([`super::theory`]; `g` the Gauss-Markov curve of unit std), linear in the squared
//! coefficients `c = (Q^2, N^2, sigma^2, K^2, R^2)` for a given correlation time `Tc`.
//!
//! Method:
//!
//! 1. **Weighted least squares with non-negative coefficients.** The weight of a point is the
//!    inverse variance of its estimate, `edf / (2 AVAR^2)` ([`super::confidence`]), with `AVAR`
//!    the fitted model's (iteratively reweighted, so that points that happen to fall low do not
//!    pull the fit down). For a given `Tc` the coefficients are the non-negative least-squares
//!    solution (Lawson and Hanson's NNLS, on columns scaled to unit norm, QR solves). `Tc` is
//!    profiled: a log grid, 8 per decade, from twice the shortest averaging time to a tenth
//!    of the longest (where the process shows both its rise and its fall), refined by golden
//!    section.
//! 2. **Noise types and EDF.** The EDF of each point depend on the noise type there, which is
//!    taken from the log-log slope of the fitted model; the reweighting rounds also update them,
//!    until both the coefficients and the noise types settle.
//! 3. **Intervals.** The estimates at neighbouring averaging times are strongly correlated, so
//!    the weights alone would understate the uncertainty. The covariance of the fitted
//!    parameters is the sandwich `(J' W J)^-1 J' W C W J (J' W J)^-1`, with `J` the derivatives of
//!    the model with respect to the free parameters (the positive coefficients and `ln Tc`), `W`
//!    the weights, and `C` the covariance of the Allan variance estimates under the fitted model
//!    ([`super::covariance`]). A coefficient's 68 % interval is `c +- sd(c)` (clipped at 0), so
//!    that of `N = sqrt(N^2)` is `[sqrt(c - sd), sqrt(c + sd)]`; that of `Tc` is
//!    `Tc exp(+- sd(ln Tc))`.
//! 4. **Resolution.** A term is resolved when its coefficient exceeds twice its standard deviation
//!    (and, for the Gauss-Markov process, its peak lies within the record's averaging times).
//!    The fit is not repeated without the unresolved terms (that would make the intervals of the
//!    others too narrow, as if the model were known): they stay in the fitted model, flagged with
//!    a note, and the intervals of the resolved terms allow for them. A term the fit puts at 0
//!    gets the standard deviation of a fit that frees it, for its upper bound.

use nalgebra::{DMatrix, DVector};

use super::confidence::{NoiseType, alpha_of_slope, edf_sp1065};
use super::covariance::avar_covariance;
use super::stream::ClusterPlan;
use super::theory::{self, GM_PEAK_TAU_PER_TC, NoiseTerms, Term};

/// The squared coefficients' order: Q^2, N^2, sigma^2 (Gauss-Markov), K^2, R^2.
const TERMS: [Term; 5] = Term::ALL;

/// An Allan variance curve of one axis, as the fit sees it.
#[derive(Debug, Clone, Copy)]
pub struct Curve<'a> {
    /// Sample interval, s.
    pub dt: f64,
    /// The averaging times' cluster sizes and strides.
    pub plans: &'a [ClusterPlan],
    /// Samples of each segment of the record.
    pub segments: &'a [usize],
    /// The estimated Allan variance at each averaging time, rad^2/s^2.
    pub avar: &'a [f64],
}

impl Curve<'_> {
    fn tau(&self, i: usize) -> f64 {
        self.plans[i].m as f64 * self.dt
    }

    /// The EDF of point `i` for the noise type `noise` (segments add).
    pub fn edf(&self, i: usize, noise: NoiseType) -> f64 {
        let p = self.plans[i];
        self.segments
            .iter()
            .filter(|&&n| p.starts(n) > 0)
            .filter_map(|&n| {
                let phase_points = (n / p.stride + 1) as f64;
                edf_sp1065(phase_points, p.k() as f64, noise)
            })
            .sum::<f64>()
            .max(1.0)
    }
}

/// One fitted term: its squared coefficient (for the Gauss-Markov process: sigma^2), the standard
/// deviation of that, and whether the record resolves it (unresolved terms keep their estimate).
#[derive(Debug, Clone, PartialEq)]
pub struct TermFit {
    /// Which term.
    pub term: Term,
    /// The squared coefficient of the fitted model, SI units squared.
    pub value: f64,
    /// Its standard deviation (sandwich), SI units squared.
    pub sd: f64,
    /// Whether the record resolves the term.
    pub resolved: bool,
    /// Why not, when it is not.
    pub note: Option<String>,
}

/// The fit of one axis.
#[derive(Debug, Clone, PartialEq)]
pub struct AxisFit {
    /// The fitted noise (every term, resolved or not), SI.
    pub model: NoiseTerms,
    /// Every term, in [`Term::ALL`] order.
    pub terms: Vec<TermFit>,
    /// Standard deviation of `ln Tc` (when the Gauss-Markov term is resolved).
    pub ln_tc_sd: Option<f64>,
    /// The noise type of each point (from the fitted model's slope) and its EDF.
    pub noise: Vec<NoiseType>,
    /// The EDF of each point.
    pub edf: Vec<f64>,
    /// Weighted residual sum of squares per point of the final fit (about 1 when the model and
    /// the weights fit; the points are correlated, so not a chi-squared statistic).
    pub residual_per_point: f64,
}

/// Why a curve cannot be fitted.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum FitError {
    /// Fewer usable points than one.
    #[error("no Allan variance point above zero to fit")]
    NoPoints,
}

/// The basis function of `term` at `tau` (unit squared coefficient), given `Tc`.
fn basis(term: Term, tau: f64, tc: f64) -> f64 {
    match term {
        Term::Quantization => theory::quantization(1.0, tau),
        Term::White => theory::white(1.0, tau),
        Term::BiasInstability => theory::gauss_markov(1.0, tc, tau),
        Term::RateRandomWalk => theory::rate_random_walk(1.0, tau),
        Term::RateRamp => theory::rate_ramp(1.0, tau),
    }
}

/// The model of squared coefficients `c` and correlation time `tc`.
fn model_of(c: &[f64; 5], tc: f64) -> NoiseTerms {
    NoiseTerms {
        quantization_rad: c[0].max(0.0).sqrt(),
        arw_rad_sqrt_s: c[1].max(0.0).sqrt(),
        gm_sigma_rad_s: c[2].max(0.0).sqrt(),
        gm_tau_s: tc,
        rrw_rad_s_sqrt_s: c[3].max(0.0).sqrt(),
        rate_ramp_rad_s2: c[4].max(0.0).sqrt(),
    }
}

/// The weighted design of the allowed terms at a given `Tc`, columns scaled to unit norm.
struct Design {
    x: DMatrix<f64>,
    y: DVector<f64>,
    scale: Vec<f64>,
    /// The term index of each column.
    cols: Vec<usize>,
}

fn design(tau: &[f64], avar: &[f64], w: &[f64], allowed: &[bool; 5], tc: f64) -> Option<Design> {
    let cols: Vec<usize> = (0..5).filter(|&k| allowed[k]).collect();
    let t = tau.len();
    let mut x = DMatrix::zeros(t, cols.len());
    let y = DVector::from_fn(t, |i, _| w[i].sqrt() * avar[i]);
    for i in 0..t {
        let sw = w[i].sqrt();
        for (j, &k) in cols.iter().enumerate() {
            x[(i, j)] = sw * basis(TERMS[k], tau[i], tc);
        }
    }
    let scale: Vec<f64> = (0..cols.len()).map(|j| x.column(j).norm()).collect();
    if scale.iter().any(|&s| !(s > 0.0 && s.is_finite())) {
        return None;
    }
    for (j, s) in scale.iter().enumerate() {
        x.column_mut(j).scale_mut(1.0 / s);
    }
    Some(Design { x, y, scale, cols })
}

/// Least squares on the columns `set` of the design (QR): the coefficients of those columns.
fn least_squares_on(d: &Design, set: &[usize]) -> Option<DVector<f64>> {
    let sub = d.x.select_columns(set);
    let qr = sub.qr();
    let mut qty = d.y.clone();
    qr.q_tr_mul(&mut qty);
    qr.r()
        .solve_upper_triangular(&qty.rows(0, set.len()).into_owned())
}

/// Non-negative least squares (Lawson and Hanson 1974, algorithm NNLS): terms enter the free set
/// by the largest gradient, and leave it when their coefficient would turn negative. Returns the
/// coefficients (term order, unscaled) and the weighted residual sum of squares.
fn nnls(d: &Design) -> ([f64; 5], f64) {
    let p = d.cols.len();
    let mut x = DVector::zeros(p);
    let mut free = vec![false; p];
    let tol = 1e-12 * (d.x.transpose() * &d.y).amax();
    for _ in 0..3 * p {
        let gradient = d.x.transpose() * (&d.y - &d.x * &x);
        let Some(j) = (0..p)
            .filter(|&j| !free[j] && gradient[j] > tol)
            .max_by(|&a, &b| gradient[a].total_cmp(&gradient[b]))
        else {
            break;
        };
        free[j] = true;
        for _ in 0..3 * p {
            let set: Vec<usize> = (0..p).filter(|&k| free[k]).collect();
            let Some(sol) = least_squares_on(d, &set) else {
                free[j] = false;
                break;
            };
            if sol.iter().all(|&v| v > 0.0) {
                for (i, &k) in set.iter().enumerate() {
                    x[k] = sol[i];
                }
                break;
            }
            // Step towards the solution until the first coefficient reaches 0; it leaves.
            let alpha = set
                .iter()
                .enumerate()
                .filter(|&(i, _)| sol[i] <= 0.0)
                .map(|(i, &k)| x[k] / (x[k] - sol[i]))
                .fold(f64::INFINITY, f64::min);
            for (i, &k) in set.iter().enumerate() {
                x[k] += alpha * (sol[i] - x[k]);
                if x[k] <= 1e-15 * sol.amax() {
                    x[k] = 0.0;
                    free[k] = false;
                }
            }
        }
    }
    let rss = (&d.y - &d.x * &x).norm_squared();
    let mut c = [0.0; 5];
    for (j, &k) in d.cols.iter().enumerate() {
        c[k] = x[j] / d.scale[j];
    }
    (c, rss)
}

/// NNLS of the allowed terms at `tc` (no term at all when the design is degenerate).
fn fit_at(tau: &[f64], avar: &[f64], w: &[f64], allowed: &[bool; 5], tc: f64) -> ([f64; 5], f64) {
    match design(tau, avar, w, allowed, tc) {
        Some(d) => nnls(&d),
        None => ([0.0; 5], w.iter().zip(avar).map(|(w, a)| w * a * a).sum()),
    }
}

/// The range of `Tc` searched: the Gauss-Markov peak within the averaging times.
fn tc_range(tau: &[f64]) -> (f64, f64) {
    let (first, last) = (tau[0], tau[tau.len() - 1]);
    (TC_RANGE.0 * first, TC_RANGE.1 * last)
}

/// The correlation times searched, in units of the shortest and the longest averaging time: a
/// Gauss-Markov process shows its rise (`tau < Tc`) and its fall (from its peak at `1.89 Tc`)
/// only with `Tc` well inside the averaging times; outside it is indistinguishable from white
/// noise (`Tc` below the shortest) or a rate random walk (`Tc` near the longest), and would only
/// take a share of theirs. From `Tc = 0.1 tau_max` the fall is seen over a factor 5 in tau.
const TC_RANGE: (f64, f64) = (2.0, 0.1);

/// The fit for fixed weights: `Tc` profiled over a log grid (8 per decade), then refined by
/// golden section between the best point's neighbours.
fn fit_fixed_weights(
    tau: &[f64],
    avar: &[f64],
    w: &[f64],
    allowed: &[bool; 5],
) -> ([f64; 5], f64, f64) {
    let (lo, hi) = tc_range(tau);
    if !allowed[2] || hi <= lo {
        let (c, rss) = fit_at(tau, avar, w, allowed, 1.0);
        return (c, 1.0, rss);
    }
    let cost = |ln_tc: f64| fit_at(tau, avar, w, allowed, ln_tc.exp()).1;
    let steps = ((hi / lo).log10() * 8.0).ceil().max(2.0) as usize;
    let grid: Vec<f64> = (0..=steps)
        .map(|i| lo.ln() + (hi / lo).ln() * i as f64 / steps as f64)
        .collect();
    let costs: Vec<f64> = grid.iter().map(|&g| cost(g)).collect();
    let best = (0..grid.len())
        .min_by(|&a, &b| costs[a].total_cmp(&costs[b]))
        .expect("a grid");
    let (mut a, mut b) = (
        grid[best.saturating_sub(1)],
        grid[(best + 1).min(grid.len() - 1)],
    );
    let golden = 0.618_033_988_749_895;
    let (mut x1, mut x2) = (b - golden * (b - a), a + golden * (b - a));
    let (mut f1, mut f2) = (cost(x1), cost(x2));
    for _ in 0..24 {
        if f1 < f2 {
            (b, x2, f2) = (x2, x1, f1);
            x1 = b - golden * (b - a);
            f1 = cost(x1);
        } else {
            (a, x1, f1) = (x1, x2, f2);
            x2 = a + golden * (b - a);
            f2 = cost(x2);
        }
    }
    let ln_tc = if f1.min(f2) <= costs[best] {
        if f1 < f2 { x1 } else { x2 }
    } else {
        grid[best]
    };
    let (c, rss) = fit_at(tau, avar, w, allowed, ln_tc.exp());
    (c, ln_tc.exp(), rss)
}

/// The sandwich covariance of the parameters `cols` (squared coefficients, then `ln Tc` when the
/// Gauss-Markov term is among them with a positive value): `(J'WJ)^-1 J'W C W J (J'WJ)^-1`, with
/// `cov_avar` = C, the covariance of the Allan variance estimates.
fn sandwich(
    curve: &Curve,
    c: &[f64; 5],
    tc: f64,
    w: &[f64],
    cols: &[usize],
    cov_avar: &DMatrix<f64>,
) -> Option<DMatrix<f64>> {
    let t = curve.plans.len();
    let with_tc = cols.contains(&2) && c[2] > 0.0;
    let p = cols.len() + usize::from(with_tc);
    let mut j = DMatrix::zeros(t, p);
    for i in 0..t {
        let tau = curve.tau(i);
        for (col, &k) in cols.iter().enumerate() {
            j[(i, col)] = basis(TERMS[k], tau, tc);
        }
        if with_tc {
            let h: f64 = 1e-5;
            let d = (theory::gauss_markov(1.0, tc * h.exp(), tau)
                - theory::gauss_markov(1.0, tc * (-h).exp(), tau))
                / (2.0 * h);
            j[(i, p - 1)] = c[2] * d;
        }
    }
    let wj = DMatrix::from_fn(t, p, |i, k| w[i] * j[(i, k)]);
    let h = j.transpose() * &wj;
    // Scale to unit diagonal before inverting (the columns differ by many orders).
    let s: Vec<f64> = (0..p).map(|k| h[(k, k)].sqrt()).collect();
    if s.iter().any(|&v| !(v > 0.0 && v.is_finite())) {
        return None;
    }
    let hs = DMatrix::from_fn(p, p, |a, b| h[(a, b)] / (s[a] * s[b]));
    let hs_inv = hs.try_inverse()?;
    let h_inv = DMatrix::from_fn(p, p, |a, b| hs_inv[(a, b)] / (s[a] * s[b]));
    let a = &h_inv * wj.transpose();
    Some(&a * cov_avar * a.transpose())
}

/// The noise types and EDF of every point under `model`.
fn noise_and_edf(curve: &Curve, model: &NoiseTerms) -> (Vec<NoiseType>, Vec<f64>) {
    let noise: Vec<NoiseType> = (0..curve.plans.len())
        .map(|i| alpha_of_slope(model.avar_slope(curve.tau(i))))
        .collect();
    let edf = noise
        .iter()
        .enumerate()
        .map(|(i, &n)| curve.edf(i, n))
        .collect();
    (noise, edf)
}

/// The settled fit of the allowed terms.
struct Settled {
    c: [f64; 5],
    tc: f64,
    /// The weights of the last fit.
    w: Vec<f64>,
    rss: f64,
    noise: Vec<NoiseType>,
    edf: Vec<f64>,
}

/// Iteratively reweighted fit: each round weighs the points by `edf / (2 AVAR^2)` with the
/// previous round's model (the measured values in the first) and its noise types, until the
/// coefficients settle (relative change below 1e-7) and the noise types stay.
fn settle(curve: &Curve, tau: &[f64], allowed: &[bool; 5]) -> Settled {
    let white = NoiseTerms {
        arw_rad_sqrt_s: 1.0,
        ..Default::default()
    };
    let (mut noise, mut edf) = noise_and_edf(curve, &white);
    let mut level: Vec<f64> = curve.avar.to_vec();
    let mut previous: Option<[f64; 5]> = None;
    for _ in 0..30 {
        let w: Vec<f64> = (0..tau.len())
            .map(|i| edf[i] / (2.0 * level[i].max(curve.avar[i] * 1e-6).powi(2)))
            .collect();
        let (c, tc, rss) = fit_fixed_weights(tau, curve.avar, &w, allowed);
        let model = model_of(&c, tc);
        let (next_noise, next_edf) = noise_and_edf(curve, &model);
        let change = previous.map_or(f64::INFINITY, |p| {
            c.iter()
                .zip(&p)
                .map(|(a, b)| (a - b).abs() / a.abs().max(b.abs()).max(f64::MIN_POSITIVE))
                .fold(0.0, f64::max)
        });
        let settled = change < 1e-7 && next_noise == noise;
        level = tau.iter().map(|&t| model.avar(t)).collect();
        (noise, edf, previous) = (next_noise, next_edf, Some(c));
        if settled {
            return Settled {
                c,
                tc,
                w,
                rss,
                noise,
                edf,
            };
        }
    }
    // Not settled in 30 rounds (the noise type of a point flipping between two): the last.
    let w: Vec<f64> = (0..tau.len())
        .map(|i| edf[i] / (2.0 * level[i].max(curve.avar[i] * 1e-6).powi(2)))
        .collect();
    let (c, tc, rss) = fit_fixed_weights(tau, curve.avar, &w, allowed);
    Settled {
        c,
        tc,
        w,
        rss,
        noise,
        edf,
    }
}

/// Fits the noise terms of one axis: `ramp` allows the rate ramp (not when a linear trend was
/// removed from the record).
pub fn fit_axis(curve: &Curve, ramp: bool) -> Result<AxisFit, FitError> {
    let usable = curve
        .avar
        .iter()
        .filter(|&&a| a > 0.0 && a.is_finite())
        .count();
    if usable == 0 {
        return Err(FitError::NoPoints);
    }
    let tau: Vec<f64> = (0..curve.plans.len()).map(|i| curve.tau(i)).collect();
    let allowed = [true, true, true, true, ramp];
    let s = settle(curve, &tau, &allowed);
    let model = model_of(&s.c, s.tc);
    let cov_avar = avar_covariance(&model, curve.dt, curve.plans, curve.segments);
    // The intervals of the fitted terms: the sandwich of the positive ones. The bound of a term
    // that the fit puts at 0: the sandwich with every allowed term.
    let positive: Vec<usize> = (0..5).filter(|&k| allowed[k] && s.c[k] > 0.0).collect();
    let all: Vec<usize> = (0..5).filter(|&k| allowed[k]).collect();
    let cov_pos = sandwich(curve, &s.c, s.tc, &s.w, &positive, &cov_avar);
    let cov_all = sandwich(curve, &s.c, s.tc, &s.w, &all, &cov_avar);
    let sd = |cov: &Option<DMatrix<f64>>, cols: &[usize], k: usize| {
        let col = cols.iter().position(|&j| j == k).expect("a column");
        cov.as_ref()
            .map_or(f64::INFINITY, |m| m[(col, col)].max(0.0).sqrt())
    };
    let (tau_lo, tau_hi) = (tau[0], tau[tau.len() - 1]);
    let terms = (0..5)
        .map(|k| {
            let (value, e) = if !allowed[k] {
                (0.0, 0.0)
            } else if s.c[k] > 0.0 {
                (s.c[k], sd(&cov_pos, &positive, k))
            } else {
                (0.0, sd(&cov_all, &all, k))
            };
            let peak = GM_PEAK_TAU_PER_TC * s.tc;
            let note = if !allowed[k] {
                Some("not fitted: a linear trend was removed from the record".to_string())
            } else if value <= 0.0 {
                Some("not resolved: the fit puts it at 0".to_string())
            } else if value.partial_cmp(&(2.0 * e)) != Some(std::cmp::Ordering::Greater) {
                Some(format!(
                    "not resolved: {value:.3e} +- {e:.3e} is below 2 standard deviations"
                ))
            } else if k == 2 && !(tau_lo..=tau_hi).contains(&peak) {
                Some(format!(
                    "not resolved: its peak at {peak:.3e} s is outside the averaging times"
                ))
            } else {
                None
            };
            TermFit {
                term: TERMS[k],
                value,
                sd: e,
                resolved: note.is_none(),
                note: note.map(|n| format!("{n} (the record reaches tau = {tau_hi:.4e} s)")),
            }
        })
        .collect();
    let ln_tc_sd = if positive.contains(&2) {
        cov_pos
            .as_ref()
            .map(|m| m[(positive.len(), positive.len())].max(0.0).sqrt())
    } else {
        None
    };
    Ok(AxisFit {
        model,
        terms,
        ln_tc_sd,
        noise: s.noise,
        edf: s.edf,
        residual_per_point: s.rss / curve.plans.len() as f64,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::analysis::allan::TauSpacing;
    use crate::analysis::allan::stream::plan;

    /// A curve exactly on the model: the fit returns the model.
    #[test]
    fn recovers_an_exact_model() {
        let dt = 0.01;
        let n = 2_000_000;
        let plans = plan(n, TauSpacing::PerDecade(10));
        let truth = NoiseTerms {
            quantization_rad: 2e-8,
            arw_rad_sqrt_s: 1e-6,
            gm_sigma_rad_s: 3e-6,
            gm_tau_s: 30.0,
            rrw_rad_s_sqrt_s: 1.5e-7,
            rate_ramp_rad_s2: 0.0,
        };
        let avar: Vec<f64> = plans.iter().map(|p| truth.avar(p.m as f64 * dt)).collect();
        let curve = Curve {
            dt,
            plans: &plans,
            segments: &[n],
            avar: &avar,
        };
        let fit = fit_axis(&curve, true).unwrap();
        let m = fit.model;
        let rel = |a: f64, b: f64| (a / b - 1.0).abs();
        assert!(
            rel(m.quantization_rad, truth.quantization_rad) < 1e-4,
            "{m:?}"
        );
        assert!(rel(m.arw_rad_sqrt_s, truth.arw_rad_sqrt_s) < 1e-4, "{m:?}");
        assert!(rel(m.gm_sigma_rad_s, truth.gm_sigma_rad_s) < 1e-4, "{m:?}");
        assert!(rel(m.gm_tau_s, truth.gm_tau_s) < 1e-4, "{m:?}");
        assert!(
            rel(m.rrw_rad_s_sqrt_s, truth.rrw_rad_s_sqrt_s) < 1e-4,
            "{m:?}"
        );
        assert!(fit.terms[..4].iter().all(|t| t.resolved), "{:?}", fit.terms);
        let ramp = &fit.terms[4];
        assert!(!ramp.resolved && ramp.note.as_ref().unwrap().contains("not resolved"));
        assert!(fit.residual_per_point < 1e-12);
        assert!(fit.ln_tc_sd.unwrap() > 0.0);
    }

    #[test]
    fn white_noise_alone_drops_the_other_terms() {
        let dt = 1.0;
        let n = 100_000;
        let plans = plan(n, TauSpacing::PerDecade(10));
        let truth = NoiseTerms {
            arw_rad_sqrt_s: 1.0,
            ..Default::default()
        };
        let avar: Vec<f64> = plans.iter().map(|p| truth.avar(p.m as f64)).collect();
        let curve = Curve {
            dt,
            plans: &plans,
            segments: &[n],
            avar: &avar,
        };
        let fit = fit_axis(&curve, false).unwrap();
        assert!((fit.model.arw_rad_sqrt_s - 1.0).abs() < 1e-9);
        assert!(fit.model.gm_sigma_rad_s < 1e-6, "{:?}", fit.model);
        let resolved: Vec<bool> = fit.terms.iter().map(|t| t.resolved).collect();
        assert_eq!(resolved, [false, true, false, false, false]);
        assert!(fit.terms[4].note.as_ref().unwrap().contains("linear trend"));
        // The interval of N^2 is about the white-noise EDF's: sd/N^2 ~ sqrt(2/(1.5 n)) or more.
        let sd = fit.terms[1].sd;
        assert!(sd > (2.0 / (1.5 * n as f64)).sqrt() && sd < 0.05, "{sd}");
        assert!(fit.noise.iter().all(|&t| t == NoiseType::WhiteFm));
        assert_eq!(
            fit_axis(
                &Curve {
                    avar: &vec![0.0; plans.len()],
                    ..curve
                },
                false
            ),
            Err(FitError::NoPoints)
        );
    }
}
