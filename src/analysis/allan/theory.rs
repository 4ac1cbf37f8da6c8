//! The Allan variance of each gyro noise term (IEEE Std 952 annex C, NIST SP 1065 table 2), and
//! the noise of one axis as the sum of those terms ([`NoiseTerms`]).
//!
//! Units: SI. Averaging time `tau` in s, Allan variances in rad^2/s^2. The terms and their
//! coefficients:
//!
//! | term | coefficient | Allan variance | log-log slope of the deviation |
//! |---|---|---|---|
//! | quantization | Q, rad | `3 Q^2 / tau^2` | -1 |
//! | angle random walk (white rate) | N, rad/sqrt(s) | `N^2 / tau` | -1/2 |
//! | bias instability as first-order Gauss-Markov | sigma, rad/s; Tc, s | [`gauss_markov`] | +1/2, peak, -1/2 |
//! | rate random walk | K, rad/s/sqrt(s) | `K^2 tau / 3` | +1/2 |
//! | rate ramp | R, rad/s^2 | `R^2 tau^2 / 2` | +1 |
//!
//! fogcal represents bias instability as a Gauss-Markov process; its deviation peaks at
//! `0.61736 sigma` at `tau = 1.8926 Tc`. IEEE Std 952 defines the bias instability B of flicker
//! rate noise by the flat floor `sqrt(2 ln 2 / pi) B = 0.66428 B` of the deviation, so the
//! Gauss-Markov process whose peak is that floor has `B = 0.92937 sigma` ([`B_PER_GM_SIGMA`]).

/// White rate noise of angle random walk `n` (rad/sqrt(s)): `N^2 / tau` (slope -1/2).
pub fn white(n: f64, tau: f64) -> f64 {
    n * n / tau
}

/// First-order Gauss-Markov of std `sigma` (rad/s) and correlation time `tc` (s):
/// `(q^2 tc^2 / tau) [1 - tc/(2 tau) (3 - 4 e^{-tau/tc} + e^{-2 tau/tc})]`, `q^2 = 2 sigma^2/tc`.
/// It is `q^2 tau / 3` for `tau << tc` and `2 sigma^2 tc / tau` for `tau >> tc`; the
/// deviation peaks at 0.617 sigma near tau = 1.89 tc.
pub fn gauss_markov(sigma: f64, tc: f64, tau: f64) -> f64 {
    let x = tau / tc;
    let q2 = 2.0 * sigma * sigma / tc;
    let bracket = if x < 0.5 {
        gm_bracket_series(x)
    } else {
        gm_bracket_closed(x)
    };
    q2 * tc * tc / tau * bracket
}

/// The bracket `1 - (3 - 4 e^{-x} + e^{-2x}) / (2x)` of [`gauss_markov`] in closed form.
fn gm_bracket_closed(x: f64) -> f64 {
    1.0 - (3.0 - 4.0 * (-x).exp() + (-2.0 * x).exp()) / (2.0 * x)
}

/// The same bracket as its series `sum_{n>=3} (-1)^(n+1) (2^n - 4) x^(n-1) / (2 n!)`, for small x
/// where the closed form cancels (its numerator to `2x - 2x^3/3`, the whole to `x^2/3`).
fn gm_bracket_series(x: f64) -> f64 {
    let (mut sum, mut power, mut two_n) = (0.0, x * x / 6.0, 8.0);
    for n in 3..40 {
        let sign = if n % 2 == 1 { 1.0 } else { -1.0 };
        sum += sign * (two_n - 4.0) * power / 2.0;
        power *= x / f64::from(n + 1);
        two_n *= 2.0;
    }
    sum
}

/// Rate random walk of coefficient `k` (rad/s/sqrt(s)): `K^2 tau / 3` (slope +1/2).
pub fn rate_random_walk(k: f64, tau: f64) -> f64 {
    k * k * tau / 3.0
}

/// Quantization noise of coefficient `q` (rad): `3 Q^2 / tau^2` (slope -1).
pub fn quantization(q: f64, tau: f64) -> f64 {
    3.0 * q * q / (tau * tau)
}

/// Rate ramp of slope `r` (rad/s^2): `R^2 tau^2 / 2` (slope +1).
pub fn rate_ramp(r: f64, tau: f64) -> f64 {
    r * r * tau * tau / 2.0
}

/// The bias instability B (IEEE Std 952, the flicker floor `0.6643 B`) of the Gauss-Markov process
/// whose peak deviation `0.6174 sigma` is that floor, per unit sigma.
pub const B_PER_GM_SIGMA: f64 = 0.929_370_13;

/// The averaging time of the Gauss-Markov deviation's peak, per unit correlation time.
pub const GM_PEAK_TAU_PER_TC: f64 = 1.892_618;

/// One term of the Allan variance of a gyro axis.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Term {
    /// Quantization noise Q.
    Quantization,
    /// Angle random walk N (white rate noise).
    White,
    /// Bias instability as a first-order Gauss-Markov process (sigma, Tc).
    BiasInstability,
    /// Rate random walk K.
    RateRandomWalk,
    /// Rate ramp R.
    RateRamp,
}

impl Term {
    /// Every term, in the order of the slopes (short tau first).
    pub const ALL: [Term; 5] = [
        Term::Quantization,
        Term::White,
        Term::BiasInstability,
        Term::RateRandomWalk,
        Term::RateRamp,
    ];

    /// The name used in tables, JSON and figures (`white`, `bias_instability`, `rrw`,
    /// `quantization`, `rate_ramp`).
    pub fn name(self) -> &'static str {
        match self {
            Term::Quantization => "quantization",
            Term::White => "white",
            Term::BiasInstability => "bias_instability",
            Term::RateRandomWalk => "rrw",
            Term::RateRamp => "rate_ramp",
        }
    }
}

/// The noise of one gyro axis as Allan variance terms, SI units (0 = absent).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct NoiseTerms {
    /// Quantization Q, rad.
    pub quantization_rad: f64,
    /// Angle random walk N, rad/sqrt(s).
    pub arw_rad_sqrt_s: f64,
    /// Bias instability as Gauss-Markov: stationary std, rad/s (0 = absent).
    pub gm_sigma_rad_s: f64,
    /// Its correlation time, s (any positive value when the std is 0).
    pub gm_tau_s: f64,
    /// Rate random walk K, rad/s/sqrt(s).
    pub rrw_rad_s_sqrt_s: f64,
    /// Rate ramp R, rad/s^2.
    pub rate_ramp_rad_s2: f64,
}

impl NoiseTerms {
    /// The Allan variance of one term at `tau`, rad^2/s^2.
    pub fn term_avar(&self, term: Term, tau: f64) -> f64 {
        match term {
            Term::Quantization => quantization(self.quantization_rad, tau),
            Term::White => white(self.arw_rad_sqrt_s, tau),
            Term::BiasInstability if self.gm_sigma_rad_s > 0.0 => {
                gauss_markov(self.gm_sigma_rad_s, self.gm_tau_s, tau)
            }
            Term::BiasInstability => 0.0,
            Term::RateRandomWalk => rate_random_walk(self.rrw_rad_s_sqrt_s, tau),
            Term::RateRamp => rate_ramp(self.rate_ramp_rad_s2, tau),
        }
    }

    /// The total Allan variance at `tau` (the terms are independent, so they add), rad^2/s^2.
    pub fn avar(&self, tau: f64) -> f64 {
        Term::ALL.iter().map(|&t| self.term_avar(t, tau)).sum()
    }

    /// The log-log slope `d ln AVAR / d ln tau` of the total at `tau` (from -2 for quantization
    /// to +2 for a rate ramp); 0 where the total is 0.
    pub fn avar_slope(&self, tau: f64) -> f64 {
        let total = self.avar(tau);
        if total <= 0.0 {
            return 0.0;
        }
        // Central difference in ln tau: the Gauss-Markov term has no simple closed slope.
        let h: f64 = 1e-4;
        let up = self.avar(tau * h.exp());
        let down = self.avar(tau * (-h).exp());
        (up.ln() - down.ln()) / (2.0 * h)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn slopes_of_the_pure_terms() {
        let t = |f: fn(&mut NoiseTerms)| {
            let mut n = NoiseTerms {
                gm_tau_s: 1.0,
                ..Default::default()
            };
            f(&mut n);
            n.avar_slope(3.0)
        };
        assert!((t(|n| n.quantization_rad = 1e-6) + 2.0).abs() < 1e-6);
        assert!((t(|n| n.arw_rad_sqrt_s = 1e-6) + 1.0).abs() < 1e-6);
        assert!((t(|n| n.rrw_rad_s_sqrt_s = 1e-6) - 1.0).abs() < 1e-6);
        assert!((t(|n| n.rate_ramp_rad_s2 = 1e-6) - 2.0).abs() < 1e-6);
        // The Gauss-Markov term: +1 well below Tc, 0 at its peak, -1 well above.
        let gm = NoiseTerms {
            gm_sigma_rad_s: 1e-6,
            gm_tau_s: 10.0,
            ..Default::default()
        };
        assert!((gm.avar_slope(0.01) - 1.0).abs() < 1e-3);
        assert!(gm.avar_slope(GM_PEAK_TAU_PER_TC * 10.0).abs() < 1e-3);
        // Continuous where the series hands over to the closed form (x = 0.5).
        let (series, closed) = (gm_bracket_series(0.5), gm_bracket_closed(0.5));
        assert!((series / closed - 1.0).abs() < 1e-14, "{series} {closed}");
        let series_at = |x: f64| gauss_markov(1.0, 1.0, x) * x / 2.0;
        assert!(
            (series_at(1e-3) - (1e-6 / 3.0 - 1e-9 / 4.0 + 7e-12 / 60.0 - 1e-15 / 24.0)).abs()
                < 1e-19
        );
        assert!((gm.avar_slope(1e5) + 1.0).abs() < 1e-3);
        assert_eq!(NoiseTerms::default().avar_slope(1.0), 0.0);
    }

    #[test]
    fn b_of_the_gauss_markov_peak() {
        // The peak of the Gauss-Markov deviation is 0.6174 sigma, and the flicker floor of B is
        // sqrt(2 ln 2 / pi) B.
        let floor = (2.0 * 2f64.ln() / std::f64::consts::PI).sqrt();
        assert!((floor - 0.664_282).abs() < 1e-6);
        let (at, peak) = (1..400_000)
            .map(|i| 1e-5 * f64::from(i))
            .map(|x| (x, gauss_markov(1.0, 1.0, x).sqrt()))
            .fold((0.0, 0.0), |a, b| if b.1 > a.1 { b } else { a });
        assert!((peak - 0.617_364_3).abs() < 1e-7, "{peak}");
        assert!((at - GM_PEAK_TAU_PER_TC).abs() < 1e-3, "{at}");
        assert!((B_PER_GM_SIGMA - peak / floor).abs() < 1e-7);
    }
}
