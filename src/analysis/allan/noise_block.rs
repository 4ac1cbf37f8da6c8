//! The fitted noise in IEEE Std 952 units with 68 % intervals, and as a sweep file's `[noise]`
//! block: the keys of [`crate::config::raw::RawNoise`] (README, section "Noise models"), so the
//! block can be pasted into a sweep.
//!
//! Units and keys:
//!
//! | parameter | unit | `[noise]` key |
//! |---|---|---|
//! | angle random walk N | deg/sqrt(h) | `arw_deg_sqrt_h`: one level for the three gyros (fogcal's white noise is the sweep's grid axis), the rms of the axes' N |
//! | bias instability as Gauss-Markov, sigma and Tc | deg/h, s | `bias_instability = { sigma_deg_per_h = [x, y, z], tau_s = [x, y, z] }` |
//! | bias instability B (IEEE: the flicker floor `0.664 B`) | deg/h | (comment) `B = 0.929 sigma`, the floor of the Gauss-Markov peak |
//! | rate random walk K | deg/h/sqrt(h) | `rrw_deg_per_h_sqrt_h = [x, y, z]` |
//! | quantization Q | arcsec | `quantization_arcsec = [x, y, z]` |
//! | rate ramp R | deg/h^2 | (comment) not a noise of fogcal's model |
//!
//! An axis whose term is not resolved gets 0 (no such noise) and a comment with its 68 % upper
//! bound (estimate plus one standard deviation); a term resolved on no axis is left out. `seeds` and `master_seed` are not fitted: the
//! block carries placeholders so that it parses, and says so.

use serde::Serialize;

use crate::model::units::{
    arcsec_to_rad, arw_deg_sqrt_h_to_rad_sqrt_s, rad_per_s_to_deg_per_h, rrw_deg_per_h_sqrt_h_to_si,
};

use super::fit::{AxisFit, TermFit};
use super::theory::B_PER_GM_SIGMA;

/// One parameter of one axis, in its IEEE unit.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Param {
    /// The estimate (0 when not resolved).
    pub value: f64,
    /// The 68 % interval (when resolved).
    pub lo: Option<f64>,
    /// Upper end of the 68 % interval (resolved), or the 68 % upper bound (not resolved).
    pub hi: f64,
    /// Whether the record resolves it.
    pub resolved: bool,
    /// Why not, when not.
    pub note: Option<String>,
}

/// The parameters of one axis.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct AxisNoise {
    /// `x`, `y` or `z`.
    pub axis: &'static str,
    /// Angle random walk N, deg/sqrt(h).
    pub arw_deg_sqrt_h: Param,
    /// Bias instability B, deg/h (the Gauss-Markov process's peak as a flicker floor).
    pub bias_instability_deg_per_h: Param,
    /// Gauss-Markov std, deg/h.
    pub gm_sigma_deg_per_h: Param,
    /// Gauss-Markov correlation time, s.
    pub gm_tau_s: Param,
    /// Rate random walk K, deg/h/sqrt(h).
    pub rrw_deg_per_h_sqrt_h: Param,
    /// Quantization Q, arcsec.
    pub quantization_arcsec: Param,
    /// Rate ramp R, deg/h^2.
    pub rate_ramp_deg_per_h2: Param,
    /// Weighted residual sum of squares per point.
    pub residual_per_point: f64,
}

/// A coefficient `X = sqrt(c)` from its squared fit `c +- sd`, times `unit`.
fn coefficient(t: &TermFit, unit: f64) -> Param {
    if t.resolved {
        Param {
            value: t.value.sqrt() * unit,
            lo: Some((t.value - t.sd).max(0.0).sqrt() * unit),
            hi: (t.value + t.sd).sqrt() * unit,
            resolved: true,
            note: None,
        }
    } else {
        Param {
            value: 0.0,
            lo: None,
            hi: (t.value.max(0.0) + t.sd.max(0.0)).sqrt() * unit,
            resolved: false,
            note: t.note.clone(),
        }
    }
}

fn scaled(p: &Param, f: f64) -> Param {
    Param {
        value: p.value * f,
        lo: p.lo.map(|v| v * f),
        hi: p.hi * f,
        ..p.clone()
    }
}

/// The parameters of each axis in IEEE units.
pub fn axes(fits: &[AxisFit]) -> Vec<AxisNoise> {
    let arw = 1.0 / arw_deg_sqrt_h_to_rad_sqrt_s(1.0);
    let deg_h = rad_per_s_to_deg_per_h(1.0);
    let rrw = 1.0 / rrw_deg_per_h_sqrt_h_to_si(1.0);
    let arcsec = 1.0 / arcsec_to_rad(1.0);
    fits.iter()
        .zip(["x", "y", "z"])
        .map(|(f, axis)| {
            let gm = coefficient(&f.terms[2], deg_h);
            let tau = match (f.terms[2].resolved, f.ln_tc_sd) {
                (true, Some(sd)) => Param {
                    value: f.model.gm_tau_s,
                    lo: Some(f.model.gm_tau_s * (-sd).exp()),
                    hi: f.model.gm_tau_s * sd.exp(),
                    resolved: true,
                    note: None,
                },
                _ => Param {
                    value: 0.0,
                    lo: None,
                    hi: 0.0,
                    resolved: false,
                    note: f.terms[2].note.clone(),
                },
            };
            AxisNoise {
                axis,
                quantization_arcsec: coefficient(&f.terms[0], arcsec),
                arw_deg_sqrt_h: coefficient(&f.terms[1], arw),
                bias_instability_deg_per_h: scaled(&gm, B_PER_GM_SIGMA),
                gm_sigma_deg_per_h: gm,
                gm_tau_s: tau,
                rrw_deg_per_h_sqrt_h: coefficient(&f.terms[3], rrw),
                rate_ramp_deg_per_h2: coefficient(&f.terms[4], deg_h * 3600.0),
                residual_per_point: f.residual_per_point,
            }
        })
        .collect()
}

/// `1.234e-3 [1.2e-3, 1.3e-3]` or `not resolved (< 2e-4)`.
fn describe(p: &Param) -> String {
    match p.lo {
        Some(lo) if p.resolved => format!("{:.4e} [{lo:.3e}, {:.3e}]", p.value, p.hi),
        _ => format!("not resolved (< {:.2e})", p.hi),
    }
}

/// The comment line of a per-axis parameter.
fn comment(axes: &[AxisNoise], get: impl Fn(&AxisNoise) -> &Param) -> String {
    axes.iter()
        .map(|a| format!("{} {}", a.axis, describe(get(a))))
        .collect::<Vec<_>>()
        .join("; ")
}

fn array(values: impl Iterator<Item = f64>) -> String {
    let v: Vec<String> = values.map(|x| format!("{x:.4e}")).collect();
    format!("[{}]", v.join(", "))
}

/// A per-axis key: the array (0 where not resolved), or a commented-out line when no axis
/// resolves it.
fn per_axis_key(
    out: &mut String,
    key: &str,
    axes: &[AxisNoise],
    get: impl Fn(&AxisNoise) -> &Param,
) {
    if axes.iter().any(|a| get(a).resolved) {
        out.push_str(&format!(
            "{key} = {}\n",
            array(axes.iter().map(|a| get(a).value))
        ));
    } else {
        out.push_str(&format!("# {key}: resolved on no axis, left out\n"));
    }
}

/// The `[noise]` block, with a header comment naming `origin`.
pub fn noise_toml(axes: &[AxisNoise], origin: &str) -> String {
    let mut s = format!(
        "# fogcal allan: the noise of {origin}, fitted to its Allan variance\n\
         # (weighted least squares; 68 % intervals in brackets; --json gives every number).\n\
         # Paste this table into a sweep file in place of its [noise] table; seeds and\n\
         # master_seed are not fitted: choose them.\n[noise]\n"
    );
    let n2: Vec<f64> = axes
        .iter()
        .filter(|a| a.arw_deg_sqrt_h.resolved)
        .map(|a| a.arw_deg_sqrt_h.value.powi(2))
        .collect();
    let arw = if n2.is_empty() {
        0.0
    } else {
        (n2.iter().sum::<f64>() / n2.len() as f64).sqrt()
    };
    s += &format!(
        "# angle random walk N, deg/sqrt(h): {}\n# (one white-noise level for the three gyros: the rms of the resolved axes)\narw_deg_sqrt_h = [{arw:.4e}]\n",
        comment(axes, |a| &a.arw_deg_sqrt_h)
    );
    s += &format!(
        "# bias instability as Gauss-Markov, sigma deg/h: {}\n#   correlation time tau_s, s: {}\n#   B = 0.929 sigma (IEEE Std 952's flicker floor 0.664 B at the peak), deg/h: {}\n",
        comment(axes, |a| &a.gm_sigma_deg_per_h),
        comment(axes, |a| &a.gm_tau_s),
        comment(axes, |a| &a.bias_instability_deg_per_h)
    );
    if axes.iter().any(|a| a.gm_sigma_deg_per_h.resolved) {
        let taus: Vec<f64> = axes
            .iter()
            .filter(|a| a.gm_tau_s.resolved)
            .map(|a| a.gm_tau_s.value)
            .collect();
        let fill = taus.iter().sum::<f64>() / taus.len().max(1) as f64;
        s += &format!(
            "bias_instability = {{ sigma_deg_per_h = {}, tau_s = {} }}\n",
            array(axes.iter().map(|a| a.gm_sigma_deg_per_h.value)),
            array(axes.iter().map(|a| if a.gm_tau_s.resolved {
                a.gm_tau_s.value
            } else {
                fill
            }))
        );
    } else {
        s += "# bias_instability: resolved on no axis, left out\n";
    }
    s += &format!(
        "# rate random walk K, deg/h/sqrt(h): {}\n",
        comment(axes, |a| &a.rrw_deg_per_h_sqrt_h)
    );
    per_axis_key(&mut s, "rrw_deg_per_h_sqrt_h", axes, |a| {
        &a.rrw_deg_per_h_sqrt_h
    });
    s += &format!(
        "# quantization Q, arcsec: {}\n",
        comment(axes, |a| &a.quantization_arcsec)
    );
    per_axis_key(&mut s, "quantization_arcsec", axes, |a| {
        &a.quantization_arcsec
    });
    s += &format!(
        "# rate ramp R, deg/h^2: {} (fogcal's noise model has no ramp: a drift, not noise)\n",
        comment(axes, |a| &a.rate_ramp_deg_per_h2)
    );
    s += "seeds = 8\nmaster_seed = 1\n";
    s
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::analysis::allan::confidence::NoiseType;
    use crate::analysis::allan::theory::{NoiseTerms, Term};

    fn term(term: Term, value: f64, sd: f64, resolved: bool) -> TermFit {
        TermFit {
            term,
            value: if resolved { value } else { 0.0 },
            sd,
            resolved,
            note: (!resolved).then(|| "not resolved: test".to_string()),
        }
    }

    fn fit(n: f64, gm: Option<(f64, f64)>, k: Option<f64>) -> AxisFit {
        let (s, tc) = gm.unwrap_or((0.0, 1.0));
        AxisFit {
            model: NoiseTerms {
                arw_rad_sqrt_s: n,
                gm_sigma_rad_s: s,
                gm_tau_s: tc,
                rrw_rad_s_sqrt_s: k.unwrap_or(0.0),
                ..Default::default()
            },
            terms: vec![
                term(Term::Quantization, 0.0, 1e-18, false),
                term(Term::White, n * n, 0.01 * n * n, true),
                term(Term::BiasInstability, s * s, 0.1 * s * s, gm.is_some()),
                term(
                    Term::RateRandomWalk,
                    k.unwrap_or(0.0).powi(2),
                    1e-20,
                    k.is_some(),
                ),
                term(Term::RateRamp, 0.0, 1e-24, false),
            ],
            ln_tc_sd: gm.map(|_| 0.2),
            noise: vec![NoiseType::WhiteFm],
            edf: vec![100.0],
            residual_per_point: 1.0,
        }
    }

    /// The block, pasted into the smoke sweep in place of its [noise] table, parses and
    /// validates, and gives the fitted values back.
    #[test]
    fn the_block_is_a_valid_noise_table_of_a_sweep() {
        let n = arw_deg_sqrt_h_to_rad_sqrt_s(0.002);
        let s = crate::model::units::deg_per_h_to_rad_per_s(0.01);
        let k = rrw_deg_per_h_sqrt_h_to_si(0.03);
        let fits = [
            fit(n, Some((s, 40.0)), Some(k)),
            fit(n, None, Some(k)),
            fit(n, Some((2.0 * s, 60.0)), None),
        ];
        let a = axes(&fits);
        assert!((a[0].arw_deg_sqrt_h.value - 0.002).abs() < 1e-12);
        assert!((a[0].bias_instability_deg_per_h.value - 0.01 * B_PER_GM_SIGMA).abs() < 1e-12);
        let block = noise_toml(&a, "test.csv");
        let smoke = include_str!("../../../sweeps/smoke.toml");
        let head = &smoke[..smoke.find("[noise]").unwrap()];
        let cfg = crate::config::Config::from_toml(&format!("{head}{block}"), "pasted")
            .unwrap_or_else(|e| panic!("{e}\n{block}"));
        let model = &cfg.points[0].spec.noise_model;
        let gm = model.bias_instability.unwrap();
        assert!((gm.sigma_rad_s[0] / s - 1.0).abs() < 1e-4, "{block}");
        assert_eq!(gm.sigma_rad_s[1], 0.0);
        // The unresolved axis takes the mean of the resolved correlation times.
        assert!((gm.tau_s[1] - 50.0).abs() < 1e-9, "{block}");
        let rrw = model.rate_random_walk.unwrap();
        assert!((rrw[0] / k - 1.0).abs() < 1e-4 && rrw[2] == 0.0);
        assert!(model.quantization_rad.is_none(), "{block}");
        assert!(block.contains("# quantization_arcsec: resolved on no axis"));
        assert!((cfg.points[0].level.arw_rad_sqrt_s / n - 1.0).abs() < 1e-4);
        assert!(block.contains("not resolved (<"));
    }
}
