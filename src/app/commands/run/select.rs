//! `--only`: the units a run is restricted to, named as failed units are reported.

use crate::config::Config;
use crate::model::experiment::UnitNoise;
use crate::store::checkpoint::unit_key;

/// A unit named on the command line: `sigma=1e-7,seed=3` (the form failed units are reported in),
/// or `point=4,seed=3` by its grid point (`sigma_index`; the form of sweeps with axes, where a
/// sigma names several grid points).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct UnitSelector {
    /// The noise level, rad/s.
    pub sigma_rad_s: Option<f64>,
    /// The grid point.
    pub point: Option<u32>,
    /// The seed.
    pub seed: u32,
}

/// A `--only` value that does not parse.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum SelectorError {
    /// A number that does not parse.
    #[error("{key} {value:?}: {reason}")]
    Number {
        /// `sigma`, `point` or `seed`.
        key: &'static str,
        /// The text given.
        value: String,
        /// Why it does not parse.
        reason: String,
    },
    /// A part that is none of `sigma=`, `point=`, `seed=`.
    #[error("{part:?}: expected sigma=<rad/s>,seed=<index> or point=<grid point>,seed=<index>")]
    Part {
        /// The part.
        part: String,
    },
    /// No seed, or neither sigma nor point.
    #[error("{text:?}: give sigma=<rad/s> (or point=<grid point>) and seed=<index>")]
    Incomplete {
        /// The value given.
        text: String,
    },
}

fn number<T: std::str::FromStr>(key: &'static str, value: &str) -> Result<T, SelectorError>
where
    T::Err: std::fmt::Display,
{
    value.parse::<T>().map_err(|e| SelectorError::Number {
        key,
        value: value.to_string(),
        reason: e.to_string(),
    })
}

impl std::str::FromStr for UnitSelector {
    type Err = SelectorError;

    fn from_str(text: &str) -> Result<Self, SelectorError> {
        let (mut sigma, mut point, mut seed) = (None, None, None);
        for part in text.split(',') {
            match part.trim().split_once('=') {
                Some(("sigma", v)) => sigma = Some(number("sigma", v)?),
                Some(("point", v)) => point = Some(number("point", v)?),
                Some(("seed", v)) => seed = Some(number("seed", v)?),
                _ => {
                    return Err(SelectorError::Part {
                        part: part.to_string(),
                    });
                }
            }
        }
        match (sigma.is_some() || point.is_some(), seed) {
            (true, Some(seed)) => Ok(Self {
                sigma_rad_s: sigma,
                point,
                seed,
            }),
            _ => Err(SelectorError::Incomplete {
                text: text.to_string(),
            }),
        }
    }
}

impl UnitSelector {
    /// Whether it names unit `u`.
    pub fn matches(&self, u: &UnitNoise) -> bool {
        self.seed == u.seed
            && self.point.is_none_or(|p| p == u.sigma_index)
            && self
                .sigma_rad_s
                .is_none_or(|s| (s - u.sigma_rad_s).abs() <= 1e-9 * u.sigma_rad_s.abs())
    }

    /// The selector of a unit, as printed for reruns: by sigma, or by grid point in a sweep with
    /// axes.
    pub fn key_of(cfg: &Config, u: &UnitNoise) -> String {
        unit_key(cfg, u)
    }

    /// As given, for messages.
    pub fn describe(&self) -> String {
        let mut parts = Vec::new();
        if let Some(s) = self.sigma_rad_s {
            parts.push(format!("sigma={s:e}"));
        }
        if let Some(p) = self.point {
            parts.push(format!("point={p}"));
        }
        parts.push(format!("seed={}", self.seed));
        parts.join(",")
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn parses_both_forms_and_names_what_is_wrong() {
        let s: UnitSelector = "sigma=1e-7,seed=3".parse().unwrap();
        assert_eq!((s.sigma_rad_s, s.point, s.seed), (Some(1e-7), None, 3));
        let s: UnitSelector = "point=4, seed=0".parse().unwrap();
        assert_eq!((s.sigma_rad_s, s.point, s.seed), (None, Some(4), 0));
        assert_eq!(s.describe(), "point=4,seed=0");
        let err = |t: &str| t.parse::<UnitSelector>().unwrap_err().to_string();
        assert!(err("sigma=x,seed=1").starts_with("sigma \"x\": "));
        assert!(err("seed=1").contains("give sigma=<rad/s>"));
        assert!(err("sigma=1e-7").contains("give sigma=<rad/s>"));
        assert!(err("rate=2,seed=1").contains("expected sigma=<rad/s>,seed=<index>"));
    }
}
