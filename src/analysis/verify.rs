//! `fogcal verify`: the noiseless verification of the paper's section 3.
//!
//! Runs the whole chain without noise and reports, for every feedback pass and method, each
//! quantity's truth, estimate, absolute error (estimate - truth) and relative error in percent
//! (null where the truth is 0, e.g. the paper's D_yz). Values are in the configuration's units:
//! scale factors dimensionless, biases deg/h, angles deg. The check of the last pass: every
//! relative error within the tolerance, and where the truth is 0, the absolute error within the
//! tolerance times the largest truth of the same group (scale factors, biases, angles).
//!
//! This module runs the chain and returns the report (and its text form); the binary prints
//! it.

use serde::Serialize;

use crate::config::{Config, named};
use crate::model::calibration::Solver;
use crate::model::coefficients::{GyroErrors, Quantity};
use crate::model::experiment::{Experiment, PassOutcome, RunError, UnitNoise};
use crate::model::spec::{ExperimentSpec, Method};

/// The paper's bound on the relative error of the noiseless verification, %.
pub const PAPER_TOLERANCE_PCT: f64 = 4.8e-10;

/// The outcome of `fogcal verify` (its `--json` is this struct's serde form).
#[derive(Debug, Clone, Serialize)]
pub struct VerifyReport {
    /// The configuration's name.
    pub config: String,
    /// The solver of the configuration.
    #[serde(with = "named")]
    pub solver: Solver,
    /// One report per configured method.
    pub methods: Vec<MethodReport>,
    /// Over the last pass, per method (by its spelling).
    pub max_abs_rel_error_pct: std::collections::BTreeMap<String, f64>,
}

/// The passes of one method.
#[derive(Debug, Clone, Serialize)]
pub struct MethodReport {
    /// The method.
    #[serde(with = "named")]
    pub method: Method,
    /// Every feedback pass, the first identification first.
    pub passes: Vec<PassReport>,
}

/// The quantities of one pass.
#[derive(Debug, Clone, Serialize)]
pub struct PassReport {
    /// Feedback pass, 0 = first identification.
    pub pass: u32,
    /// The quantities the solver determines, in the paper's order.
    pub quantities: Vec<QuantityReport>,
}

/// One quantity's truth and estimate, in the configuration's units.
#[derive(Debug, Clone, Serialize)]
pub struct QuantityReport {
    /// The quantity (its spelling in JSON, under `name`).
    #[serde(rename = "name", with = "named")]
    pub quantity: Quantity,
    /// Its unit: `""` (dimensionless), `deg/h` or `deg`.
    pub unit: &'static str,
    /// The true value.
    pub truth: f64,
    /// The estimate.
    pub estimate: f64,
    /// estimate - truth.
    pub abs_error: f64,
    /// 100 (estimate - truth) / truth; `None` where the truth is 0.
    pub rel_error_pct: Option<f64>,
}

/// Run the noiseless chain of `cfg` with its configured solver (no white noise and none of the
/// configured noise models).
pub fn verify(cfg: &Config) -> Result<VerifyReport, RunError> {
    let mut noiseless = cfg.spec(0).clone();
    noiseless.noise_model = crate::model::noise::NoiseModel::white();
    let exp = Experiment::new(&noiseless)?;
    let passes = exp.run_unit(&UnitNoise {
        sigma_index: 0,
        sigma_rad_s: 0.0,
        seed: 0,
    })?;
    Ok(report(&cfg.name, &noiseless, exp.truth(), &passes))
}

/// The report of the noiseless `passes` of `spec`, whose true coefficients are `truth`.
fn report(
    name: &str,
    spec: &ExperimentSpec,
    truth: &GyroErrors,
    passes: &[PassOutcome],
) -> VerifyReport {
    let mut methods = Vec::new();
    let mut max = std::collections::BTreeMap::new();
    for &method in &spec.methods {
        let reports: Vec<PassReport> = passes
            .iter()
            .map(|p| pass_report(spec, truth, p, method))
            .collect();
        let last = reports.last().expect("at least one pass");
        let worst = last
            .quantities
            .iter()
            .filter_map(|q| q.rel_error_pct)
            .fold(0.0, |a: f64, b| a.max(b.abs()));
        max.insert(method.name().to_string(), worst);
        methods.push(MethodReport {
            method,
            passes: reports,
        });
    }
    VerifyReport {
        config: name.to_string(),
        solver: spec.solver,
        methods,
        max_abs_rel_error_pct: max,
    }
}

/// Every quantity of the configured solver in one pass of one method, in display units.
fn pass_report(
    spec: &ExperimentSpec,
    truth: &GyroErrors,
    p: &PassOutcome,
    method: Method,
) -> PassReport {
    let est = p
        .method(method)
        .estimate(spec.solver)
        .expect("configured solver is evaluated");
    let quantities = spec
        .solver
        .quantities()
        .iter()
        .map(|&q| {
            let unit = q.unit();
            let t = unit.from_internal(truth.value(q));
            let e = unit.from_internal(est.value(q).expect("solver determines its quantities"));
            QuantityReport {
                quantity: q,
                unit: unit.symbol(),
                truth: t,
                estimate: e,
                abs_error: e - t,
                rel_error_pct: (t != 0.0).then(|| 100.0 * (e - t) / t),
            }
        })
        .collect();
    PassReport {
        pass: p.pass,
        quantities,
    }
}

impl VerifyReport {
    /// The quantities of the last pass that fail the check at `tolerance_pct`.
    pub fn failures(&self, tolerance_pct: f64) -> Vec<String> {
        let mut out = Vec::new();
        for m in &self.methods {
            let last = m.passes.last().expect("at least one pass");
            for q in &last.quantities {
                let bad = match q.rel_error_pct {
                    Some(r) => r.is_nan() || r.abs() > tolerance_pct,
                    None => {
                        let scale = group_scale(&last.quantities, q.quantity);
                        q.abs_error.is_nan() || q.abs_error.abs() > tolerance_pct / 100.0 * scale
                    }
                };
                if bad {
                    let rel = q.rel_error_pct.map_or("truth 0".to_string(), |r| {
                        format!("relative error {r:+.3e} %")
                    });
                    out.push(format!(
                        "{} {}: {rel}, absolute error {:+.3e} {}",
                        m.method.name(),
                        q.quantity.name(),
                        q.abs_error,
                        q.unit
                    ));
                }
            }
        }
        out
    }

    /// A human-readable table, like the paper's section 3.
    pub fn to_text(&self) -> String {
        use std::fmt::Write;
        let mut s = String::new();
        let _ = writeln!(
            s,
            "fogcal verify: {} (noiseless), solver {}",
            self.config, self.solver
        );
        for m in &self.methods {
            for p in &m.passes {
                let _ = writeln!(s, "\nmethod {}, pass {}", m.method.name(), p.pass);
                let _ = writeln!(
                    s,
                    "  {:<6} {:>22} {:>22} {:>12} {:>14}",
                    "", "truth", "estimate", "abs error", "rel error %"
                );
                for q in &p.quantities {
                    let rel = q
                        .rel_error_pct
                        .map_or("-".to_string(), |r| format!("{r:+.3e}"));
                    let unit = if q.unit.is_empty() {
                        String::new()
                    } else {
                        format!(" {}", q.unit)
                    };
                    let _ = writeln!(
                        s,
                        "  {:<6} {:>22} {:>22} {:>+12.3e} {:>14}",
                        q.quantity.name(),
                        format!("{:.10e}{unit}", q.truth),
                        format!("{:.10e}{unit}", q.estimate),
                        q.abs_error,
                        rel
                    );
                }
            }
        }
        let _ = writeln!(s, "\nmax |relative error| of the last pass:");
        for (m, v) in &self.max_abs_rel_error_pct {
            let _ = writeln!(s, "  {m:<12} {v:.3e} %");
        }
        s
    }
}

/// The largest |truth| among the quantities of `quantity`'s group (those of its unit: scale
/// factors, biases or angles), the scale of an absolute error where the truth is 0.
fn group_scale(qs: &[QuantityReport], quantity: Quantity) -> f64 {
    qs.iter()
        .filter(|q| q.quantity.unit() == quantity.unit())
        .map(|q| q.truth.abs())
        .fold(0.0, f64::max)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn verify_ignores_the_noise_models() {
        let plain = Config::paper();
        let text = format!(
            "{}bias_instability = {{ sigma_deg_per_h = 0.01, tau_s = 30 }}\nrrw_deg_per_h_sqrt_h = 0.01\n",
            crate::config::PAPER_TOML
        );
        let colored = Config::from_toml(&text, "colored").unwrap();
        assert!(!colored.spec(0).noise_model.is_white());
        let a = serde_json::to_string(&verify(&plain).unwrap()).unwrap();
        let b = serde_json::to_string(&verify(&colored).unwrap()).unwrap();
        assert_eq!(a, b);
    }
}
