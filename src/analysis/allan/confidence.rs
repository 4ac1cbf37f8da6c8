//! Confidence intervals of Allan deviation estimates from their equivalent degrees of freedom.
//!
//! Method: an Allan variance estimate `A` with `edf` equivalent degrees of freedom is distributed
//! about as `AVAR chi^2_edf / edf`, so the interval of the true deviation at confidence `c` is
//! `[sqrt(edf A / chi^2_{(1+c)/2}), sqrt(edf A / chi^2_{(1-c)/2})]` (NIST SP 1065 eq. 45; IEEE
//! Std 952 annex C). fogcal reports `c` = 68.27 %, one standard deviation of a normal variable
//! ([`ONE_SIGMA`]), as allantools' `confidence_interval` does by default.
//!
//! The EDF depends on the noise type that dominates at `tau`: the power-law exponent `alpha` of
//! the rate spectral density `S_y(f) ~ f^alpha` (gyro rates play the part of the fractional
//! frequency `y` of clocks, angles that of the phase `x`):
//!
//! | alpha | noise (clock name) | gyro term | AVAR slope |
//! |---|---|---|---|
//! | +2 | white PM | quantization | -2 |
//! | 0 | white FM | angle random walk | -1 |
//! | -1 | flicker FM | bias instability | 0 |
//! | -2 | random-walk FM | rate random walk (and rate ramp) | +1 |
//!
//! The EDF of the fully overlapping estimator at cluster size `m` over `N` phase points (`N - 1`
//! rate samples) are the approximations of NIST SP 1065 table 5 (after Howe, Allan and Barnes
//! 1981), [`edf_sp1065`]. fogcal takes `alpha` at each tau from the log-log slope of the fitted
//! noise model there ([`alpha_of_slope`]): below -1.5 white PM, below -0.5 white FM, below 0.5
//! flicker FM, else random-walk FM (a rate ramp, slope +2, is given the random-walk EDF, the
//! smallest). A strided estimate ([`super::stream`]) is the fully overlapping estimator of the
//! phase decimated by its stride, so its EDF is that of the decimated record; the segments of a
//! record split at gaps are independent, so their EDF add.
//!
//! Note on flicker FM at `m = 1`: SP 1065 gives `2 (N - 2)^2 / (2.3 N - 4.9)`; allantools'
//! `edf_simple` (2024.06) has `2 (N - 2) / (2.3 N - 4.9)`, which is below 1 for any N (a
//! dropped square). fogcal uses the squared form.

use statrs::distribution::{ChiSquared, ContinuousCDF};

/// The confidence of a one-sigma interval, `erf(1 / sqrt 2)`.
pub const ONE_SIGMA: f64 = 0.682_689_492_137_085_9;

/// A power-law noise type, by the exponent `alpha` of the rate spectral density.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum NoiseType {
    /// alpha = +2: white phase (angle) noise, the quantization term.
    WhitePm,
    /// alpha = 0: white frequency (rate) noise, angle random walk.
    WhiteFm,
    /// alpha = -1: flicker frequency (rate) noise, the bias instability floor.
    FlickerFm,
    /// alpha = -2: random-walk frequency (rate) noise, rate random walk.
    RandomWalkFm,
}

impl NoiseType {
    /// The exponent alpha of `S_y(f) ~ f^alpha`.
    pub fn alpha(self) -> i32 {
        match self {
            NoiseType::WhitePm => 2,
            NoiseType::WhiteFm => 0,
            NoiseType::FlickerFm => -1,
            NoiseType::RandomWalkFm => -2,
        }
    }
}

/// The noise type whose Allan variance has the log-log slope nearest `slope`.
pub fn alpha_of_slope(slope: f64) -> NoiseType {
    if slope < -1.5 {
        NoiseType::WhitePm
    } else if slope < -0.5 {
        NoiseType::WhiteFm
    } else if slope < 0.5 {
        NoiseType::FlickerFm
    } else {
        NoiseType::RandomWalkFm
    }
}

/// The EDF of the fully overlapping Allan variance at cluster size `m` over `n_phase` phase
/// points, for noise type `noise` (NIST SP 1065 table 5). `None` when the estimator has no start
/// (`n_phase <= 2m`).
pub fn edf_sp1065(n_phase: f64, m: f64, noise: NoiseType) -> Option<f64> {
    let n = n_phase;
    if n <= 2.0 * m || m < 1.0 {
        return None;
    }
    let edf = match noise {
        NoiseType::WhitePm => (n + 1.0) * (n - 2.0 * m) / (2.0 * (n - m)),
        NoiseType::WhiteFm => {
            (3.0 * (n - 1.0) / (2.0 * m) - 2.0 * (n - 2.0) / n) * (4.0 * m * m)
                / (4.0 * m * m + 5.0)
        }
        NoiseType::FlickerFm if m == 1.0 => 2.0 * (n - 2.0) * (n - 2.0) / (2.3 * n - 4.9),
        NoiseType::FlickerFm => 5.0 * n * n / (4.0 * m * (n + 3.0 * m)),
        NoiseType::RandomWalkFm => {
            (n - 2.0) / (m * (n - 3.0) * (n - 3.0))
                * ((n - 1.0) * (n - 1.0) - 3.0 * m * (n - 1.0) + 4.0 * m * m)
        }
    };
    // The approximations fail for the shortest records (N = 3, ...): never below one.
    Some(if edf.is_finite() { edf.max(1.0) } else { 1.0 })
}

/// The chi-squared quantile `chi^2_p(edf)`: statrs' inverse CDF, or above 1e5 degrees of
/// freedom the Wilson-Hilferty cube (relative error below 1e-9 there, for the one-sigma tails).
pub fn chi2_quantile(p: f64, edf: f64) -> f64 {
    if edf <= 1e5 {
        ChiSquared::new(edf)
            .expect("positive degrees of freedom")
            .inverse_cdf(p)
    } else {
        let z = std::f64::consts::SQRT_2 * statrs::function::erf::erf_inv(2.0 * p - 1.0);
        let a = 2.0 / (9.0 * edf);
        edf * (1.0 - a + z * a.sqrt()).powi(3)
    }
}

/// The interval of an Allan deviation `adev` with `edf` degrees of freedom at `confidence`:
/// `(lo, hi)`, in the unit of `adev`.
pub fn interval(adev: f64, edf: f64, confidence: f64) -> (f64, f64) {
    let tail = (1.0 - confidence) / 2.0;
    let lo = adev * (edf / chi2_quantile(1.0 - tail, edf)).sqrt();
    let hi = adev * (edf / chi2_quantile(tail, edf)).sqrt();
    (lo, hi)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sp1065_table_5_values() {
        // Hand-evaluated from the table's formulas.
        let n = 1001.0;
        let wf = edf_sp1065(n, 10.0, NoiseType::WhiteFm).unwrap();
        let expected = (3.0 * 1000.0 / 20.0 - 2.0 * 999.0 / 1001.0) * 400.0 / 405.0;
        assert!((wf - expected).abs() < 1e-12);
        let wp = edf_sp1065(n, 10.0, NoiseType::WhitePm).unwrap();
        assert!((wp - 1002.0 * 981.0 / (2.0 * 991.0)).abs() < 1e-12);
        let ff = edf_sp1065(n, 10.0, NoiseType::FlickerFm).unwrap();
        assert!((ff - 5.0 * n * n / (40.0 * 1031.0)).abs() < 1e-12);
        let ff1 = edf_sp1065(n, 1.0, NoiseType::FlickerFm).unwrap();
        assert!((ff1 - 2.0 * 999.0 * 999.0 / (2.3 * n - 4.9)).abs() < 1e-9);
        let rw = edf_sp1065(n, 10.0, NoiseType::RandomWalkFm).unwrap();
        let e = 999.0 / (10.0 * 998.0 * 998.0) * (1e6 - 30_000.0 + 400.0);
        assert!((rw - e).abs() < 1e-12);
        assert_eq!(edf_sp1065(20.0, 10.0, NoiseType::WhiteFm), None);
        // More averaging, fewer degrees of freedom; the slower the noise, the fewer.
        let at = |m, t| edf_sp1065(1e5, m, t).unwrap();
        assert!(at(10.0, NoiseType::WhiteFm) > at(100.0, NoiseType::WhiteFm));
        assert!(at(100.0, NoiseType::WhiteFm) > at(100.0, NoiseType::RandomWalkFm));
    }

    #[test]
    fn chi2_quantiles_and_intervals() {
        // chi^2 quantiles of 1 and 10 degrees of freedom (scipy.stats.chi2.ppf). For one degree
        // of freedom it is the square of the normal quantile of (1 + p) / 2 = 0.92067: 1.40961^2.
        assert!((chi2_quantile(0.841_344_746, 1.0) - 1.986_996_712_7).abs() < 1e-8);
        assert!((chi2_quantile(0.158_655_254, 10.0) - 5.680_617_712_1).abs() < 1e-8);
        // Against scipy.stats.chi2.ppf at the one-sigma tails, exact and Wilson-Hilferty.
        let scipy = [
            (1e3, 955.293_577_983_495_7, 1_044.706_481_300_647_3),
            (1e4, 9_858.583_360_795_425, 10_141.416_645_130_75),
            (1e5, 99_552.787_895_509_1, 100_447.212_105_083_5),
            (1e7, 9_995_527.864_194_075, 10_004_472.135_805_931),
        ];
        let tail = (1.0 - ONE_SIGMA) / 2.0;
        for (k, lo, hi) in scipy {
            assert!(
                (chi2_quantile(tail, k) / lo - 1.0).abs() < 1e-9,
                "{k}: {}",
                chi2_quantile(tail, k)
            );
            assert!(
                (chi2_quantile(1.0 - tail, k) / hi - 1.0).abs() < 1e-9,
                "{k}"
            );
        }
        // Many degrees of freedom: the interval is about adev (1 +- 1/sqrt(2 edf)).
        let (lo, hi) = interval(1.0, 2e6, ONE_SIGMA);
        let half = 1.0 / (2.0 * 2e6f64).sqrt();
        assert!((1.0 - lo - half).abs() < 1e-3 * half, "{lo}");
        assert!((hi - 1.0 - half).abs() < 1e-3 * half, "{hi}");
        let (lo, hi) = interval(1.0, 2.0, ONE_SIGMA);
        assert!(lo < 0.8 && hi > 1.5, "{lo} {hi}");
    }

    #[test]
    fn slopes_map_to_noise_types() {
        assert_eq!(alpha_of_slope(-2.0), NoiseType::WhitePm);
        assert_eq!(alpha_of_slope(-1.0), NoiseType::WhiteFm);
        assert_eq!(alpha_of_slope(0.1), NoiseType::FlickerFm);
        assert_eq!(alpha_of_slope(1.0), NoiseType::RandomWalkFm);
        assert_eq!(alpha_of_slope(2.0), NoiseType::RandomWalkFm);
        assert_eq!(NoiseType::WhitePm.alpha(), 2);
    }
}
