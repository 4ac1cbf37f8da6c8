//! The overlapping Allan variance of a rate record held in memory (NIST SP 1065 eq. 11): the
//! reference implementation that the streaming estimator ([`super::stream`]) is tested against,
//! the cluster sizes of the averaging times, and the exact Allan variance of a sampled process
//! from its autocovariance.
//!
//! Conventions: a record is `N` rate samples `y_k` (rad/s), each the mean rate over `dt`
//! seconds. The cluster size is `m` samples, the averaging time `tau = m dt`. The overlapping
//! Allan variance is computed from the angle `theta_j = dt sum_{k<j} y_k` (`j = 0..=N`) as
//! `AVAR(tau) = sum_{j=0}^{N-2m} (theta_{j+2m} - 2 theta_{j+m} + theta_j)^2 / (2 tau^2 (N - 2m + 1))`,
//! O(N) per tau from one cumulative sum. The mean rate is removed before summing (the second
//! difference cancels it; removing it keeps the cumulative sum small). `tau` runs over octaves
//! (`m = 1, 2, 4, ...`) or a log grid, up to `m <= (N - 1) / 2`.
//!
//! Statistical uncertainty, roughly: with `n = floor(N / m)` independent clusters, the relative
//! standard deviation of an Allan deviation estimate is about `1 / sqrt(2 (n - 1))` (IEEE Std 952
//! annex C; overlapping estimates are at least that good), [`relative_uncertainty`]; the
//! intervals that fogcal reports come from the equivalent degrees of freedom of
//! [`super::confidence`].

/// How the averaging times are spaced.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum TauSpacing {
    /// `m = 1, 2, 4, 8, ...`
    Octave,
    /// About this many distinct cluster sizes per decade, log-spaced (rounded, deduplicated).
    PerDecade(u32),
}

/// The cluster sizes `m` for a record of `n` samples: every `m >= 1` with `2 m <= n - 1`.
pub fn cluster_sizes(n: usize, spacing: TauSpacing) -> Vec<usize> {
    let max = n.saturating_sub(1) / 2;
    let mut out = Vec::new();
    match spacing {
        TauSpacing::Octave => {
            let mut m = 1;
            while m <= max {
                out.push(m);
                m *= 2;
            }
        }
        TauSpacing::PerDecade(p) => {
            let p = f64::from(p.max(1));
            let mut i = 0.0;
            loop {
                let m = 10f64.powf(i / p).round() as usize;
                if m > max {
                    break;
                }
                if out.last() != Some(&m) {
                    out.push(m);
                }
                i += 1.0;
            }
        }
    }
    out
}

/// One point of an Allan deviation curve.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AllanPoint {
    /// Cluster size, samples.
    pub m: usize,
    /// Averaging time `m dt`, s.
    pub tau_s: f64,
    /// Overlapping Allan deviation, rad/s.
    pub adev: f64,
    /// Independent clusters `floor(N / m)`.
    pub clusters: usize,
}

/// Overlapping Allan deviation of `rate` (samples `dt` apart) at the cluster sizes `ms`
/// (each must satisfy `1 <= m`, `2 m <= N - 1`; others are skipped).
pub fn overlapping_adev(rate: &[f64], dt: f64, ms: &[usize]) -> Vec<AllanPoint> {
    let n = rate.len();
    if n == 0 {
        return Vec::new();
    }
    let mean = rate.iter().sum::<f64>() / n as f64;
    let mut theta = Vec::with_capacity(n + 1);
    let mut acc = 0.0;
    theta.push(0.0);
    for &y in rate {
        acc += (y - mean) * dt;
        theta.push(acc);
    }
    ms.iter()
        .filter(|&&m| m >= 1 && 2 * m < n)
        .map(|&m| {
            let terms = n - 2 * m + 1;
            let mut sum = 0.0;
            for j in 0..terms {
                let d = theta[j + 2 * m] - 2.0 * theta[j + m] + theta[j];
                sum += d * d;
            }
            let tau = m as f64 * dt;
            AllanPoint {
                m,
                tau_s: tau,
                adev: (sum / (2.0 * tau * tau * terms as f64)).sqrt(),
                clusters: n / m,
            }
        })
        .collect()
}

/// The relative standard deviation of an Allan deviation estimate from `clusters` independent
/// clusters: `1 / sqrt(2 (clusters - 1))` (infinite for fewer than two).
pub fn relative_uncertainty(clusters: usize) -> f64 {
    if clusters < 2 {
        f64::INFINITY
    } else {
        1.0 / (2.0 * (clusters as f64 - 1.0)).sqrt()
    }
}

/// The exact Allan variance of a sampled stationary process with autocovariance `r(j)` (lag `j`
/// samples) at cluster size `m`: half the variance of the difference of two adjacent cluster
/// means, `AVAR = [2m r(0) + 2 sum_{j=1}^{2m-1} a_j r(j)] / (2 m^2)`, with `a_j = 2m - 3j` for
/// `j <= m` and `-(2m - j)` for `m <= j < 2m` (the autocorrelation of the cluster-difference
/// weights). For checking the continuous formulas against the discretised processes.
pub fn avar_from_autocovariance(m: usize, r: impl Fn(usize) -> f64) -> f64 {
    let mf = m as f64;
    let mut s = 2.0 * mf * r(0);
    for j in 1..2 * m {
        let a = if j <= m {
            2.0 * mf - 3.0 * j as f64
        } else {
            -(2.0 * mf - j as f64)
        };
        s += 2.0 * a * r(j);
    }
    s / (2.0 * mf * mf)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::analysis::allan::theory;
    use crate::model::noise::{GaussMarkov, GaussMarkovProcess, Quantizer, RandomWalk};
    use nalgebra::Vector3;
    use rand::SeedableRng;
    use rand_distr::{Distribution, StandardNormal};
    use rand_xoshiro::Xoshiro256PlusPlus;

    /// Tolerance: 4 standard deviations of the estimate (fixed in advance, not tuned), for the
    /// points with at least `MIN_CLUSTERS` independent clusters.
    const K_SIGMA: f64 = 4.0;
    const MIN_CLUSTERS: usize = 16;

    fn rng(seed: u64) -> Xoshiro256PlusPlus {
        Xoshiro256PlusPlus::seed_from_u64(seed)
    }

    /// Three axes of a record, one `Vec` per axis.
    fn record(n: usize, mut next: impl FnMut() -> Vector3<f64>) -> [Vec<f64>; 3] {
        let mut out = [
            Vec::with_capacity(n),
            Vec::with_capacity(n),
            Vec::with_capacity(n),
        ];
        for _ in 0..n {
            let v = next();
            for i in 0..3 {
                out[i].push(v[i]);
            }
        }
        out
    }

    /// Every point with enough clusters matches `theory(tau)` (an Allan variance) within the
    /// tolerance; returns how many points were checked.
    fn check(axes: &[Vec<f64>; 3], dt: f64, theory: impl Fn(f64) -> f64, what: &str) -> usize {
        let ms = cluster_sizes(axes[0].len(), TauSpacing::Octave);
        let mut checked = 0;
        for (axis, y) in axes.iter().enumerate() {
            for p in overlapping_adev(y, dt, &ms) {
                if p.clusters < MIN_CLUSTERS {
                    continue;
                }
                let expected = theory(p.tau_s).sqrt();
                let tol = K_SIGMA * relative_uncertainty(p.clusters);
                let rel = p.adev / expected - 1.0;
                assert!(
                    rel.abs() < tol,
                    "{what}, axis {axis}, tau {} s (m {}, {} clusters): adev {:.4e}, theory {:.4e}, {:+.2} % > {:.2} %",
                    p.tau_s,
                    p.m,
                    p.clusters,
                    p.adev,
                    expected,
                    100.0 * rel,
                    100.0 * tol
                );
                checked += 1;
            }
        }
        checked
    }

    #[test]
    fn cluster_sizes_are_octaves_or_log_spaced_within_the_record() {
        assert_eq!(cluster_sizes(20, TauSpacing::Octave), vec![1, 2, 4, 8]);
        assert_eq!(cluster_sizes(2, TauSpacing::Octave), Vec::<usize>::new());
        let log = cluster_sizes(1001, TauSpacing::PerDecade(5));
        assert_eq!(
            log,
            vec![1, 2, 3, 4, 6, 10, 16, 25, 40, 63, 100, 158, 251, 398]
        );
    }

    #[test]
    fn overlapping_adev_of_a_known_sequence() {
        // y = (0, 2, 0, 2, ...): at m = 1 every second difference of theta is +-2 dt, so
        // AVAR = 4 dt^2 / (2 dt^2) = 2; at m = 2 the clusters all have mean 1: AVAR = 0.
        let y: Vec<f64> = (0..101)
            .map(|k| if k % 2 == 0 { 0.0 } else { 2.0 })
            .collect();
        let p = overlapping_adev(&y, 0.5, &[1, 2]);
        assert!((p[0].adev - 2f64.sqrt()).abs() < 1e-12, "{p:?}");
        assert!(p[1].adev.abs() < 1e-12, "{p:?}");
        assert_eq!((p[0].clusters, p[1].clusters, p[1].tau_s), (101, 50, 1.0));
    }

    #[test]
    fn white_rate_noise_has_slope_minus_half_at_n_over_sqrt_tau() {
        let (dt, sigma): (f64, f64) = (0.01, 3e-6);
        let mut r = rng(1);
        let axes = record(1 << 20, || {
            Vector3::from_fn(|_, _| StandardNormal.sample(&mut r)) * sigma
        });
        let n = sigma * dt.sqrt();
        assert!(check(&axes, dt, |tau| theory::white(n, tau), "white") > 40);
    }

    #[test]
    fn gauss_markov_formula_is_the_limit_of_the_sampled_process() {
        // The continuous formula against the exact Allan variance of the sampled (AR(1))
        // process, r(j) = sigma^2 phi^j: they agree to O(dt/tau).
        let (sigma, tc, dt): (f64, f64, f64) = (1.0, 10.0, 0.01);
        let phi = (-dt / tc).exp();
        for m in [100, 300, 1000, 3000, 10_000] {
            let tau = m as f64 * dt;
            let exact = avar_from_autocovariance(m, |j| sigma * sigma * phi.powi(j as i32));
            let formula = theory::gauss_markov(sigma, tc, tau);
            assert!(
                (exact / formula - 1.0).abs() < 2.0 / m as f64,
                "m {m}: {exact} vs {formula}"
            );
        }
        // The limits and the peak.
        let g = |tau| theory::gauss_markov(sigma, tc, tau);
        assert!((g(1e-4) / (2.0 / tc * 1e-4 / 3.0) - 1.0).abs() < 1e-4);
        assert!((g(1e6) / (2.0 * tc / 1e6) - 1.0).abs() < 1e-4);
        let (tau_peak, peak) = (1..4000)
            .map(|i| 0.001 * i as f64 * tc)
            .map(|t| (t, g(t).sqrt()))
            .fold((0.0, 0.0), |a, b| if b.1 > a.1 { b } else { a });
        assert!((tau_peak / tc - 1.89).abs() < 0.01, "{tau_peak}");
        assert!((peak - 0.6174).abs() < 1e-3, "{peak}");
        // The general formula reproduces white noise: r = delta.
        let w = avar_from_autocovariance(7, |j| if j == 0 { 4.0 } else { 0.0 });
        assert!((w - 4.0 / 7.0).abs() < 1e-15);
    }

    #[test]
    fn bias_instability_matches_the_gauss_markov_allan_curve() {
        // tc = 2 s at 100 Hz over 2^20 samples (10 486 s): the rise, the peak near 3.8 s
        // (0.617 sigma, the "flat" region of bias instability) and the fall are all covered.
        let (dt, tc, sigma): (f64, f64, f64) = (0.01, 2.0, 1e-6);
        let p = GaussMarkov {
            sigma_rad_s: [sigma; 3],
            tau_s: [tc; 3],
        };
        let mut g = GaussMarkovProcess::new(&p, dt, rng(2));
        let axes = record(1 << 20, || g.sample());
        // Against the exact Allan variance of the sampled process (which the continuous formula
        // approaches, see above).
        let phi = (-dt / tc).exp();
        let theory_at = |tau: f64| {
            let m = (tau / dt).round() as usize;
            avar_from_autocovariance(m, |j| sigma * sigma * phi.powi(j as i32))
        };
        assert!(check(&axes, dt, theory_at, "bias instability") > 40);
        // The peak of the measured curve: 0.617 sigma within its uncertainty.
        let peak = overlapping_adev(&axes[0], dt, &[(1.89 * tc / dt) as usize])[0];
        let tol = K_SIGMA * relative_uncertainty(peak.clusters);
        assert!((peak.adev / (0.6174 * sigma) - 1.0).abs() < tol, "{peak:?}");
    }

    #[test]
    fn rate_random_walk_has_slope_plus_half_at_k_sqrt_tau_over_3() {
        let (dt, k): (f64, f64) = (0.01, 2e-7);
        let mut w = RandomWalk::new(&[k; 3], dt, rng(3));
        let axes = record(1 << 20, || w.sample());
        // Sampled walk: exactly K^2 tau / 3 + K^2 dt^2 / (6 tau) (the second term is the
        // sampling, below 1 % from m = 4 on); compare with the continuous formula from m = 8.
        let checked = check(
            &axes,
            dt,
            |tau| {
                if tau < 8.0 * dt {
                    theory::rate_random_walk(k, tau) + k * k * dt * dt / (6.0 * tau)
                } else {
                    theory::rate_random_walk(k, tau)
                }
            },
            "rate random walk",
        );
        assert!(checked > 30);
    }

    #[test]
    fn quantization_has_slope_minus_one_at_sqrt3_q_over_tau() {
        // Quantize a white-noise record whose per-sample angle noise is one quantum (so the
        // rounding errors are independent and uniform); the quantization error alone has
        // Allan deviation sqrt(3) Q / tau, and the output white + quantization.
        let (dt, q): (f64, f64) = (0.01, 1e-8);
        let quantum = q * 12f64.sqrt();
        let sigma = quantum / dt;
        let mut r = rng(4);
        let mut quant = Quantizer::new(&[q; 3], dt, &mut r);
        let omega = Vector3::new(7.29e-5, 1.3e-5, -4e-5);
        let mut errors = Vec::new();
        let output = record(1 << 20, || {
            let w: Vector3<f64> = Vector3::from_fn(|_, _| StandardNormal.sample(&mut r)) * sigma;
            let e = quant.error(&(omega + w));
            errors.push(e);
            w + e
        });
        let err_axes = record(errors.len(), {
            let mut it = errors.iter();
            move || *it.next().unwrap()
        });
        assert!(
            check(
                &err_axes,
                dt,
                |tau| theory::quantization(q, tau),
                "quantization"
            ) > 40
        );
        let n = sigma * dt.sqrt();
        let total = |tau| theory::white(n, tau) + theory::quantization(q, tau);
        assert!(check(&output, dt, total, "white + quantization") > 40);
        // Without the quantization term the short-tau points fail: the test can tell.
        let ms = [1];
        let p = overlapping_adev(&output[0], dt, &ms)[0];
        let white_only = theory::white(n, p.tau_s).sqrt();
        assert!(p.adev / white_only - 1.0 > 10.0 * relative_uncertainty(p.clusters));
    }
}
