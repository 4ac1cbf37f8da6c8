//! Two-sample tests and the false-discovery-rate correction used by `fogcal compare`.
//!
//! Pure numerics on slices of f64: the Welch t-test on the difference of two means, the F-test
//! on the ratio of two variances (both two-sided), and the Benjamini-Hochberg step-up procedure.
//! The t and F distributions come from `statrs`. The samples are the per-seed errors of one cell,
//! which are linear in the gyro's Gaussian white noise to first order, so the normal-theory F-test
//! applies (its level is checked on synthetic normal samples below, and on real runs by
//! `tests/it/compare.rs`).

use statrs::distribution::{ContinuousCDF, FisherSnedecor, StudentsT};

/// Mean and sample variance (ddof 1) of `x`; the variance is 0 for fewer than two values.
pub fn mean_var(x: &[f64]) -> (f64, f64) {
    let n = x.len() as f64;
    let mean = x.iter().sum::<f64>() / n;
    if x.len() < 2 {
        return (mean, 0.0);
    }
    let ss: f64 = x.iter().map(|v| (v - mean).powi(2)).sum();
    (mean, ss / (n - 1.0))
}

/// Root mean square of `x`.
pub fn rms(x: &[f64]) -> f64 {
    (x.iter().map(|v| v * v).sum::<f64>() / x.len() as f64).sqrt()
}

/// Result of a two-sided two-sample test.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TestResult {
    /// The test statistic (t for Welch, var(a)/var(b) for F).
    pub statistic: f64,
    /// Degrees of freedom (Welch-Satterthwaite for t; the numerator's for F).
    pub df: f64,
    /// Two-sided p-value, in [0, 1].
    pub p: f64,
}

/// Welch's two-sample t-test of equal means (unequal variances), two-sided. Needs at least two
/// values in each sample. When both samples have zero variance the means either agree (p = 1)
/// or differ with certainty (p = 0).
pub fn welch(a: &[f64], b: &[f64]) -> TestResult {
    let (ma, va) = mean_var(a);
    let (mb, vb) = mean_var(b);
    let (na, nb) = (a.len() as f64, b.len() as f64);
    let (sa, sb) = (va / na, vb / nb);
    let se2 = sa + sb;
    if se2 == 0.0 {
        let p = if ma == mb { 1.0 } else { 0.0 };
        return TestResult {
            statistic: 0.0,
            df: na + nb - 2.0,
            p,
        };
    }
    let t = (ma - mb) / se2.sqrt();
    let df = se2 * se2 / (sa * sa / (na - 1.0) + sb * sb / (nb - 1.0));
    let dist = StudentsT::new(0.0, 1.0, df).expect("df > 0");
    let p = (2.0 * dist.cdf(-t.abs())).clamp(0.0, 1.0);
    TestResult {
        statistic: t,
        df,
        p,
    }
}

/// F-test of equal variances, two-sided: `2 min(P(F <= f), P(F >= f))` with
/// `f = var(a) / var(b)` on (n_a - 1, n_b - 1) degrees of freedom. Needs at least two values in
/// each sample. Zero variances: p = 1 when both are 0, p = 0 when only one is.
pub fn f_test(a: &[f64], b: &[f64]) -> TestResult {
    let (_, va) = mean_var(a);
    let (_, vb) = mean_var(b);
    let (da, db) = (a.len() as f64 - 1.0, b.len() as f64 - 1.0);
    if va == 0.0 || vb == 0.0 {
        let p = if va == vb { 1.0 } else { 0.0 };
        let statistic = if vb == 0.0 { f64::MAX } else { 0.0 };
        return TestResult {
            statistic,
            df: da,
            p,
        };
    }
    let f = va / vb;
    let dist = FisherSnedecor::new(da, db).expect("df > 0");
    let lower = dist.cdf(f);
    let upper = dist.sf(f);
    TestResult {
        statistic: f,
        df: da,
        p: (2.0 * lower.min(upper)).clamp(0.0, 1.0),
    }
}

/// Benjamini-Hochberg adjusted p-values ("q-values"), in the order of `p`: a hypothesis is
/// rejected at false-discovery rate `q` when its adjusted value is <= `q`. Same definition as
/// R's `p.adjust(method = "BH")` and scipy's `false_discovery_control(method="bh")`.
pub fn benjamini_hochberg(p: &[f64]) -> Vec<f64> {
    let m = p.len();
    let mut order: Vec<usize> = (0..m).collect();
    order.sort_by(|&i, &j| p[i].total_cmp(&p[j]));
    let mut adjusted = vec![0.0; m];
    let mut running = 1.0_f64;
    for (rank, &i) in order.iter().enumerate().rev() {
        let v = p[i] * m as f64 / (rank + 1) as f64;
        running = running.min(v);
        adjusted[i] = running.min(1.0);
    }
    adjusted
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;
    use rand_distr::{Distribution, Normal};
    use rand_xoshiro::Xoshiro256PlusPlus;

    // Reference values from scipy 1.17.1 (numpy 2), computed for this test:
    //   a = [1.2, 0.8, 1.9, 1.4, 0.7, 1.1, 1.6, 1.3]
    //   b = [2.1, 1.7, 2.9, 1.2, 2.5, 2.2, 3.1, 1.9, 2.6, 2.0]
    //   scipy.stats.ttest_ind(a, b, equal_var=False)
    //     -> statistic -4.24293058949171, pvalue 0.0006401166661546, df 15.7565062945597
    //   F = var(a, ddof=1) / var(b, ddof=1) = 0.481704943557805,
    //   p = 2 min(f.cdf(F, 7, 9), f.sf(F, 7, 9)) = 0.347851062833976
    //   scipy.stats.false_discovery_control([0.01, 0.04, 0.03, 0.005, 0.5, 0.2, 0.001], method="bh")
    //     -> [0.0233333, 0.056, 0.0525, 0.0175, 0.5, 0.2333333, 0.007]
    const A: [f64; 8] = [1.2, 0.8, 1.9, 1.4, 0.7, 1.1, 1.6, 1.3];
    const B: [f64; 10] = [2.1, 1.7, 2.9, 1.2, 2.5, 2.2, 3.1, 1.9, 2.6, 2.0];

    fn close(a: f64, b: f64, rel: f64) -> bool {
        (a - b).abs() <= rel * b.abs()
    }

    #[test]
    fn welch_matches_scipy() {
        let r = welch(&A, &B);
        assert!(close(r.statistic, -4.24293058949171, 1e-12), "{r:?}");
        assert!(close(r.df, 15.7565062945597, 1e-12), "{r:?}");
        assert!(close(r.p, 0.0006401166661546, 1e-8), "{r:?}");
        // Symmetric in the samples, but for the sign of t.
        let s = welch(&B, &A);
        assert!(close(s.statistic, 4.24293058949171, 1e-12) && close(s.p, r.p, 1e-12));
    }

    #[test]
    fn f_test_matches_scipy() {
        let r = f_test(&A, &B);
        assert!(close(r.statistic, 0.481704943557805, 1e-12), "{r:?}");
        assert!(close(r.p, 0.347851062833976, 1e-8), "{r:?}");
        let s = f_test(&B, &A);
        assert!(close(s.p, r.p, 1e-9), "two-sided: {s:?} vs {r:?}");
    }

    #[test]
    fn benjamini_hochberg_matches_scipy() {
        let p = [0.01, 0.04, 0.03, 0.005, 0.5, 0.2, 0.001];
        let want = [
            0.023333333333333334,
            0.055999999999999994,
            0.0525,
            0.0175,
            0.5,
            0.23333333333333336,
            0.007,
        ];
        for (g, w) in benjamini_hochberg(&p).iter().zip(want) {
            assert!(close(*g, w, 1e-12), "{g} vs {w}");
        }
        assert!(benjamini_hochberg(&[]).is_empty());
    }

    #[test]
    fn degenerate_samples_give_definite_p() {
        assert_eq!(welch(&[1.0, 1.0], &[1.0, 1.0]).p, 1.0);
        assert_eq!(welch(&[1.0, 1.0], &[2.0, 2.0]).p, 0.0);
        assert_eq!(f_test(&[1.0, 1.0], &[1.0, 1.0]).p, 1.0);
        assert_eq!(f_test(&[1.0, 1.0], &[1.0, 2.0]).p, 0.0);
    }

    /// Under the null (both samples from one normal law) each test rejects at its nominal level,
    /// and BH over a family of true nulls rejects anything at most at the nominal rate: the
    /// property the nightly regression relies on when only the master seed changes.
    #[test]
    fn level_is_nominal_on_normal_samples() {
        let mut rng = Xoshiro256PlusPlus::seed_from_u64(2026);
        let normal = Normal::new(0.3, 2.0).unwrap();
        let (trials, n, alpha) = (4000, 32, 0.05);
        let (mut t_rej, mut f_rej) = (0, 0);
        for _ in 0..trials {
            let a: Vec<f64> = (0..n).map(|_| normal.sample(&mut rng)).collect();
            let b: Vec<f64> = (0..n).map(|_| normal.sample(&mut rng)).collect();
            t_rej += usize::from(welch(&a, &b).p < alpha);
            f_rej += usize::from(f_test(&a, &b).p < alpha);
        }
        // Binomial(4000, 0.05): std 0.0034; accept within 4 std.
        for (name, r) in [("welch", t_rej), ("F", f_rej)] {
            let rate = r as f64 / trials as f64;
            assert!((rate - alpha).abs() < 0.014, "{name}: rate {rate}");
        }
        // Families of 100 true nulls: P(any BH rejection at q) <= q.
        let (families, m, q) = (400, 100, 0.05);
        let mut any = 0;
        for _ in 0..families {
            let p: Vec<f64> = (0..m)
                .map(|_| {
                    let a: Vec<f64> = (0..16).map(|_| normal.sample(&mut rng)).collect();
                    let b: Vec<f64> = (0..16).map(|_| normal.sample(&mut rng)).collect();
                    welch(&a, &b).p
                })
                .collect();
            any += usize::from(benjamini_hochberg(&p).iter().any(|&v| v <= q));
        }
        let rate = any as f64 / families as f64;
        // Binomial(400, 0.05): std 0.011.
        assert!(rate < q + 0.035, "BH family-wise rate {rate}");
    }

    /// A real shift or spread change of the size the nightly must catch is detected.
    #[test]
    fn power_against_a_shift_and_a_spread_change() {
        let mut rng = Xoshiro256PlusPlus::seed_from_u64(7);
        let base = Normal::new(0.0, 1.0).unwrap();
        let a: Vec<f64> = (0..256).map(|_| base.sample(&mut rng)).collect();
        let shifted: Vec<f64> = (0..256).map(|_| base.sample(&mut rng) + 0.5).collect();
        let wider: Vec<f64> = (0..256).map(|_| 1.5 * base.sample(&mut rng)).collect();
        assert!(welch(&a, &shifted).p < 1e-6);
        assert!(f_test(&a, &wider).p < 1e-6);
    }
}
