//! The `[noise]` section: the white-noise grid (the sweep's primary axis) in both of its units,
//! and the noise processes besides white noise, converted once to SI
//! ([`crate::model::noise`] documents the conversions).

use super::NoiseLevel;
use super::error::{ConfigError, err, finite, positive};
use super::raw::{PerAxis, RawGrid, RawNoise};
use crate::model::noise::{GaussMarkov, NoiseModel, correlation_cholesky};
use crate::model::units::{
    arcsec_to_rad, arw_deg_sqrt_h_to_rad_sqrt_s, arw_to_sigma, deg_per_h_to_rad_per_s,
    rrw_deg_per_h_sqrt_h_to_si, sigma_to_arw,
};

/// The white-noise grid of `[noise]`: exactly one of `sigma_rad_s`, `arw_rad_sqrt_s` and
/// `arw_deg_sqrt_h`, at the sample rate `rate_hz`.
pub(crate) fn levels(n: &RawNoise, rate_hz: f64) -> Result<Vec<NoiseLevel>, ConfigError> {
    let given = [
        n.sigma_rad_s.is_some(),
        n.arw_rad_sqrt_s.is_some(),
        n.arw_deg_sqrt_h.is_some(),
    ];
    if given.iter().filter(|&&g| g).count() > 1 {
        return Err(err(
            "noise.arw_rad_sqrt_s",
            "given",
            "give only one of noise.sigma_rad_s, noise.arw_rad_sqrt_s and noise.arw_deg_sqrt_h",
        ));
    }
    let levels: Vec<NoiseLevel> = match (&n.sigma_rad_s, &n.arw_rad_sqrt_s) {
        (None, None) => match &n.arw_deg_sqrt_h {
            Some(g) => grid("noise.arw_deg_sqrt_h", g)?
                .into_iter()
                .map(|a| {
                    let arw = arw_deg_sqrt_h_to_rad_sqrt_s(a);
                    NoiseLevel {
                        sigma_rad_s: arw_to_sigma(arw, rate_hz),
                        arw_rad_sqrt_s: arw,
                    }
                })
                .collect(),
            None => {
                return Err(err(
                    "noise.sigma_rad_s",
                    "missing",
                    "give noise.sigma_rad_s, noise.arw_rad_sqrt_s or noise.arw_deg_sqrt_h",
                ));
            }
        },
        (Some(_), Some(_)) => unreachable!("refused above"),
        (Some(g), None) => grid("noise.sigma_rad_s", g)?
            .into_iter()
            .map(|s| NoiseLevel {
                sigma_rad_s: s,
                arw_rad_sqrt_s: sigma_to_arw(s, rate_hz),
            })
            .collect(),
        (None, Some(g)) => grid("noise.arw_rad_sqrt_s", g)?
            .into_iter()
            .map(|a| NoiseLevel {
                sigma_rad_s: arw_to_sigma(a, rate_hz),
                arw_rad_sqrt_s: a,
            })
            .collect(),
    };
    Ok(levels)
}

/// Validate the noise processes besides white noise and convert them to SI ([`crate::model::noise`]
/// documents the conversions). A process whose parameters are all zero is left out, so that
/// such a configuration runs the white-noise path.
pub(crate) fn noise_model(n: &RawNoise) -> Result<NoiseModel, ConfigError> {
    let per_axis = |key: &str, v: &PerAxis, positive_only: bool| -> Result<[f64; 3], ConfigError> {
        let values = v.values();
        for (i, &x) in values.iter().enumerate() {
            let k = match v {
                PerAxis::All(_) => key.to_string(),
                PerAxis::Each(_) => format!("{key}[{i}]"),
            };
            finite(&k, x)?;
            if positive_only && x <= 0.0 {
                return Err(err(&k, x, "must be positive"));
            }
            if x < 0.0 {
                return Err(err(&k, x, "must not be negative"));
            }
        }
        Ok(values)
    };
    let white_cholesky = match &n.white_correlation {
        None => None,
        Some(r) => {
            let l = correlation_cholesky(r).map_err(|e| {
                err(
                    "noise.white_correlation",
                    format!("{r:?}"),
                    format!("must be a correlation matrix: {e}"),
                )
            })?;
            (l != nalgebra::Matrix3::identity()).then_some(l)
        }
    };
    let bias_instability = match &n.bias_instability {
        None => None,
        Some(b) => {
            let sigma = per_axis(
                "noise.bias_instability.sigma_deg_per_h",
                &b.sigma_deg_per_h,
                false,
            )?;
            let tau = per_axis("noise.bias_instability.tau_s", &b.tau_s, true)?;
            (sigma != [0.0; 3]).then(|| GaussMarkov {
                sigma_rad_s: sigma.map(deg_per_h_to_rad_per_s),
                tau_s: tau,
            })
        }
    };
    let rate_random_walk = match &n.rrw_deg_per_h_sqrt_h {
        None => None,
        Some(k) => {
            let k = per_axis("noise.rrw_deg_per_h_sqrt_h", k, false)?;
            (k != [0.0; 3]).then(|| k.map(rrw_deg_per_h_sqrt_h_to_si))
        }
    };
    let quantization_rad = match &n.quantization_arcsec {
        None => None,
        Some(q) => {
            let q = per_axis("noise.quantization_arcsec", q, false)?;
            (q != [0.0; 3]).then(|| q.map(arcsec_to_rad))
        }
    };
    Ok(NoiseModel {
        white_cholesky,
        bias_instability,
        rate_random_walk,
        quantization_rad,
    })
}

/// Significant digits of the round decimals a log-grid point snaps to.
const ROUND_DIGITS: usize = 6;

/// How close (relative) a computed log-grid point must be to a round decimal to become it:
/// far above the error of `exp` (a few 1e-15), far below the spacing of 6-digit decimals.
const ROUND_TOLERANCE: f64 = 1e-12;

/// `x`, or the round decimal of at most [`ROUND_DIGITS`] significant digits within
/// [`ROUND_TOLERANCE`] of it (the double that decimal parses to), so that the log grid's
/// `9.999999999999994e-8` is stored as the `1e-7` a user writes and filters on.
fn round_decimal(x: f64) -> f64 {
    (1..=ROUND_DIGITS)
        .map(|digits| {
            format!("{x:.*e}", digits - 1)
                .parse::<f64>()
                .expect("a formatted float parses")
        })
        .find(|r| (r - x).abs() <= ROUND_TOLERANCE * x.abs())
        .unwrap_or(x)
}

/// Expand a grid, validating it.
fn grid(key: &str, g: &RawGrid) -> Result<Vec<f64>, ConfigError> {
    match *g {
        RawGrid::Log { from, to, points } => {
            let from = positive(&format!("{key}.from"), from).map_err(|_| {
                err(
                    &format!("{key}.from"),
                    from,
                    "a log grid needs positive, finite bounds",
                )
            })?;
            let to = positive(&format!("{key}.to"), to).map_err(|_| {
                err(
                    &format!("{key}.to"),
                    to,
                    "a log grid needs positive, finite bounds",
                )
            })?;
            if from > to {
                return Err(err(
                    &format!("{key}.from"),
                    from,
                    format!("must not exceed {key}.to = {to}"),
                ));
            }
            match points {
                0 => Err(err(&format!("{key}.points"), 0, "must be at least 1")),
                1 if from != to => Err(err(
                    &format!("{key}.points"),
                    1,
                    "a one-point grid needs from = to",
                )),
                1 => Ok(vec![from]),
                p => {
                    let (a, b) = (from.ln(), to.ln());
                    Ok((0..p)
                        .map(|i| match i {
                            0 => from,
                            i if i == p - 1 => to,
                            i => {
                                round_decimal((a + (b - a) * f64::from(i) / f64::from(p - 1)).exp())
                            }
                        })
                        .collect())
                }
            }
        }
        RawGrid::List(ref values) => {
            if values.is_empty() {
                return Err(err(key, "[]", "the list must not be empty"));
            }
            for (i, &v) in values.iter().enumerate() {
                let k = format!("{key}[{i}]");
                if finite(&k, v)? < 0.0 {
                    return Err(err(&k, v, "noise must not be negative"));
                }
            }
            Ok(values.clone())
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn log(from: f64, to: f64, points: u32) -> Vec<f64> {
        grid("noise.sigma_rad_s", &RawGrid::Log { from, to, points }).unwrap()
    }

    #[test]
    fn log_grid_points_on_round_decimals_are_those_decimals() {
        // The middle point of 1e-8..1e-6 is exp(ln 1e-7) = 9.999999999999994e-8 unrounded.
        assert_ne!(((1e-8f64.ln() + 1e-6f64.ln()) / 2.0).exp(), 1e-7);
        assert_eq!(log(1e-8, 1e-6, 3), [1e-8, 1e-7, 1e-6]);
        assert_eq!(log(1e-8, 1e-6, 5)[2], 1e-7);
        assert_eq!(log(2e-9, 2e-7, 3)[1], 2e-8);
        assert_eq!(log(1.0, 1e4, 5), [1.0, 10.0, 100.0, 1000.0, 1e4]);
        assert_eq!(log(1e-7, 6.25e-7, 3)[1], 2.5e-7);
    }

    #[test]
    fn log_grid_points_between_round_decimals_keep_their_computed_value() {
        // 10^-7.5 and 10^-7.75 are irrational: exactly what exp gives, as before the rounding.
        let (a, b) = (1e-8f64.ln(), 1e-6f64.ln());
        let computed = |i: u32, p: u32| (a + (b - a) * f64::from(i) / f64::from(p - 1)).exp();
        let nine = log(1e-8, 1e-6, 9);
        for i in [1, 2, 3, 5, 6, 7] {
            assert_eq!(nine[i as usize], computed(i, 9), "point {i}");
        }
        assert_eq!(nine[4], 1e-7);
        // The ends are the bounds as written.
        assert_eq!((nine[0], nine[8]), (1e-8, 1e-6));
    }
}
