//! `fogcal verify`: the noiseless verification of the paper's section 3.
//!
//! Runs the whole chain without noise and reports, for every feedback pass and method, each
//! quantity's truth, estimate, absolute error (estimate - truth) and relative error in percent
//! (null where the truth is 0, e.g. the paper's D_yz). Values are in the configuration's units:
//! scale factors dimensionless, biases deg/h, angles deg. The check of the last pass: every
//! relative error within the tolerance, and where the truth is 0, the absolute error within the
//! tolerance times the largest truth of the same group (scale factors, biases, angles).
//!
//! The accelerometer quantities (issue 16) are checked the same way, against the tolerance of
//! the gyro quantities: on the configuration's `[truth.accelerometer]` when it has one (the
//! same noiseless run then gives the gyro and the accelerometer report), else on a second
//! noiseless run of the same configuration with the built-in navigation-grade triad of
//! [`AccelerometerTruth::navigation_grade`] (the gyro report stays that of the configuration as
//! written, ideal accelerometers). Accelerometer values are in micro-g (biases), ppm (scale
//! factors) and arcsec (misalignments); where a truth is 0 the absolute error is held to the
//! tolerance times the largest truth of its group, as for the gyros.
//!
//! On a table sequence (issue 17) the same report covers the Kalman filter (solver `filter`,
//! all fifteen gyro quantities) and the traditional method on the dwell averages.
//!
//! This module runs the chain and returns the report (and its text form); the binary prints
//! it.

use serde::Serialize;

use crate::config::{Config, named};
use crate::model::accelerometer::{AccelerometerErrors, AccelerometerTruth};
use crate::model::calibration::{Estimate, Solver};
use crate::model::chain::{Chain, UnitOutcome};
use crate::model::coefficients::Quantity;
use crate::model::experiment::{RunError, UnitNoise};
use crate::model::spec::{ExperimentSpec, Method};

/// The paper's bound on the relative error of the noiseless verification, %.
pub const PAPER_TOLERANCE_PCT: f64 = 4.8e-10;

/// The outcome of `fogcal verify` (its `--json` is this struct's serde form).
#[derive(Debug, Clone, Serialize)]
pub struct VerifyReport {
    /// The configuration's name.
    pub config: String,
    /// The grid point verified (its `sigma_index` in the tables).
    pub point: usize,
    /// The grid points of the configuration.
    pub points: usize,
    /// The point's value of each sweep axis beyond sigma, as `(column, value)`.
    pub axes: Vec<(String, String)>,
    /// The solver of the configuration.
    #[serde(with = "named")]
    pub solver: Solver,
    /// One report per configured method.
    pub methods: Vec<MethodReport>,
    /// Over the last pass, per method (by its spelling).
    pub max_abs_rel_error_pct: std::collections::BTreeMap<String, f64>,
    /// The accelerometer quantities (issue 16).
    pub accelerometer: AccelerometerReport,
}

/// The noiseless recovery of the twelve accelerometer coefficients.
#[derive(Debug, Clone, Serialize)]
pub struct AccelerometerReport {
    /// Where the true accelerometer errors come from: `"configuration"` (its
    /// `[truth.accelerometer]`) or `"built-in navigation grade"`
    /// ([`AccelerometerTruth::navigation_grade`], when the configuration has none).
    pub truth: &'static str,
    /// One report per configured method, every pass, the twelve quantities.
    pub methods: Vec<MethodReport>,
    /// Over the last pass, per method (by its spelling).
    pub max_abs_rel_error_pct: std::collections::BTreeMap<String, f64>,
}

/// [`AccelerometerReport::truth`] of a configuration with `[truth.accelerometer]`.
pub const TRUTH_CONFIGURED: &str = "configuration";
/// [`AccelerometerReport::truth`] of the built-in navigation-grade case.
pub const TRUTH_BUILT_IN: &str = "built-in navigation grade";

/// The passes of one method.
#[derive(Debug, Clone, Serialize)]
pub struct MethodReport {
    /// The method.
    #[serde(with = "named")]
    pub method: Method,
    /// The solver of its estimates (the configured one; `filter` for the Kalman method, the
    /// vector solver for the traditional method on a sequence when the configured one does not
    /// apply there).
    #[serde(with = "named")]
    pub solver: Solver,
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
    /// Its unit: `""` (dimensionless), `deg/h` or `deg`; `micro-g`, `ppm` or `arcsec` for the
    /// accelerometers.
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

/// Whether [`verify_with`] checks the built-in navigation-grade accelerometers of a
/// configuration without `[truth.accelerometer]`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum BuiltInAccelerometers {
    /// Yes: a second noiseless run (`fogcal verify`).
    Check,
    /// No: the accelerometer report is empty without `[truth.accelerometer]` (`fogcal report`,
    /// whose run has no accelerometer rows then).
    Skip,
}

/// Run the noiseless chain of grid point `point` of `cfg` with its configured solver (no white
/// noise and none of the configured noise models: the point's noise level does not matter, its
/// other axes do), and the accelerometers' (see the module doc).
///
/// # Panics
/// If `point` is not a grid point of `cfg`.
pub fn verify(cfg: &Config, point: usize) -> Result<VerifyReport, RunError> {
    verify_with(cfg, point, BuiltInAccelerometers::Check)
}

/// [`verify`], with or without the built-in accelerometer case.
pub fn verify_with(
    cfg: &Config,
    point: usize,
    built_in: BuiltInAccelerometers,
) -> Result<VerifyReport, RunError> {
    let mut noiseless = cfg.spec(point).clone();
    noiseless.noise_model = crate::model::noise::NoiseModel::white();
    let passes = noiseless_passes(&noiseless)?;
    let mut report = report(cfg, point, &noiseless, &passes);
    report.accelerometer = match noiseless.accelerometer {
        Some(truth) => accelerometer_report(TRUTH_CONFIGURED, &truth, &passes),
        None if built_in == BuiltInAccelerometers::Skip => report.accelerometer,
        None => {
            let mut with = noiseless.clone();
            let truth = AccelerometerTruth::navigation_grade(0.0);
            with.accelerometer = Some(truth);
            let passes = noiseless_passes(&with)?;
            accelerometer_report(TRUTH_BUILT_IN, &truth, &passes)
        }
    };
    Ok(report)
}

/// One method's noiseless estimates in one pass, internal units: the gyro quantities of its
/// solver and, with accelerometer errors in the truth, the accelerometer coefficients.
struct MethodEstimates {
    method: Method,
    solver: Solver,
    gyro: Vec<(Quantity, f64)>,
    accelerometer: Option<AccelerometerErrors>,
}

/// Every configured method's estimates of one pass.
struct NoiselessPass {
    pass: u32,
    methods: Vec<MethodEstimates>,
}

/// Every pass of the noiseless unit of `spec`, with the white noise and the accelerometer
/// noise at 0, on either scheme: on the static one each method with the configured solver; on
/// a table sequence the traditional method with the configured solver where it applies to the
/// dwell positions (else the vector solver), the filter with its own.
fn noiseless_passes(spec: &ExperimentSpec) -> Result<Vec<NoiselessPass>, RunError> {
    let mut spec = spec.clone();
    if let Some(a) = spec.accelerometer.as_mut() {
        a.vrw_m_s_sqrt_s = [0.0; 3];
    }
    let unit = UnitNoise {
        sigma_index: 0,
        sigma_rad_s: 0.0,
        seed: 0,
    };
    let of_estimate = |method, est: &Estimate, accelerometer| MethodEstimates {
        method,
        solver: est.solver,
        gyro: est
            .solver
            .quantities()
            .iter()
            .map(|&q| (q, est.value(q).expect("solver determines its quantities")))
            .collect(),
        accelerometer,
    };
    let pass_of = |pass: u32, of: &dyn Fn(Method) -> MethodEstimates| NoiselessPass {
        pass,
        methods: spec.methods.iter().map(|&m| of(m)).collect(),
    };
    Ok(match Chain::new(&spec)?.run_unit(&unit)? {
        UnitOutcome::Static(passes) => passes
            .iter()
            .map(|p| {
                pass_of(p.pass, &|m| {
                    let est = p
                        .method(m)
                        .estimate(spec.solver)
                        .expect("configured solver is evaluated");
                    of_estimate(m, est, p.accelerometer_estimate(m).copied())
                })
            })
            .collect(),
        UnitOutcome::Sequence(passes) => passes
            .iter()
            .map(|p| {
                pass_of(p.pass, &|m| match m {
                    Method::Kalman => MethodEstimates {
                        method: m,
                        solver: Solver::Filter,
                        gyro: Quantity::GYRO
                            .iter()
                            .map(|&q| (q, p.kalman.gyro.value(q)))
                            .collect(),
                        accelerometer: spec.accelerometer.map(|_| p.kalman.accelerometer),
                    },
                    _ => {
                        let t = &p.traditional;
                        let est = t
                            .estimates
                            .iter()
                            .find(|e| e.solver == spec.solver)
                            .or_else(|| t.estimates.iter().find(|e| e.solver == Solver::Vector))
                            .expect("the vector solver runs on the dwell positions");
                        of_estimate(m, est, spec.accelerometer.map(|_| t.accelerometer))
                    }
                })
            })
            .collect(),
    })
}

/// The largest |relative error| of the last pass of `reports`.
fn worst_of_last(reports: &[PassReport]) -> f64 {
    let last = reports.last().expect("at least one pass");
    last.quantities
        .iter()
        .filter_map(|q| q.rel_error_pct)
        .fold(0.0, |a: f64, b| a.max(b.abs()))
}

/// The reports of every method of `passes`, one pass report per pass from `quantities` (`None`:
/// the method has nothing to report), and the worst relative error of each method's last pass.
fn method_reports(
    passes: &[NoiselessPass],
    quantities: impl Fn(&MethodEstimates) -> Option<Vec<QuantityReport>>,
) -> (Vec<MethodReport>, std::collections::BTreeMap<String, f64>) {
    let mut methods = Vec::new();
    let mut max = std::collections::BTreeMap::new();
    let Some(first) = passes.first() else {
        return (methods, max);
    };
    for (i, m) in first.methods.iter().enumerate() {
        let reports: Option<Vec<PassReport>> = passes
            .iter()
            .map(|p| {
                quantities(&p.methods[i]).map(|quantities| PassReport {
                    pass: p.pass,
                    quantities,
                })
            })
            .collect();
        let Some(reports) = reports else { continue };
        max.insert(m.method.name().to_string(), worst_of_last(&reports));
        methods.push(MethodReport {
            method: m.method,
            solver: m.solver,
            passes: reports,
        });
    }
    (methods, max)
}

/// The report of the noiseless `passes` of `spec`, grid point `point` of `cfg` (the gyro
/// quantities; the accelerometer part empty, [`verify`] fills it).
fn report(
    cfg: &Config,
    point: usize,
    spec: &ExperimentSpec,
    passes: &[NoiselessPass],
) -> VerifyReport {
    let truth = &spec.truth;
    let (methods, max) = method_reports(passes, |m| {
        Some(
            m.gyro
                .iter()
                .map(|&(q, e)| quantity_report(q, truth.value(q), e))
                .collect(),
        )
    });
    VerifyReport {
        config: cfg.name.clone(),
        point,
        points: cfg.points.len(),
        axes: cfg
            .axis_columns(point)
            .into_iter()
            .map(|(c, v)| (c, v.to_string()))
            .collect(),
        solver: spec.solver,
        methods,
        max_abs_rel_error_pct: max,
        accelerometer: AccelerometerReport {
            truth: TRUTH_CONFIGURED,
            methods: Vec::new(),
            max_abs_rel_error_pct: std::collections::BTreeMap::new(),
        },
    }
}

/// The accelerometer report of the noiseless `passes`, whose accelerometer truth is `truth`
/// (from `source`).
fn accelerometer_report(
    source: &'static str,
    truth: &AccelerometerTruth,
    passes: &[NoiselessPass],
) -> AccelerometerReport {
    let (methods, max) = method_reports(passes, |m| {
        let est = m.accelerometer?;
        Some(
            Quantity::ACCELEROMETER
                .iter()
                .map(|&q| quantity_report(q, truth.errors.value(q), est.value(q)))
                .collect(),
        )
    });
    AccelerometerReport {
        truth: source,
        methods,
        max_abs_rel_error_pct: max,
    }
}

/// One quantity's report from its truth and estimate in internal units.
fn quantity_report(q: Quantity, truth: f64, estimate: f64) -> QuantityReport {
    let unit = q.unit();
    let (t, e) = (unit.from_internal(truth), unit.from_internal(estimate));
    QuantityReport {
        quantity: q,
        unit: unit.symbol(),
        truth: t,
        estimate: e,
        abs_error: e - t,
        rel_error_pct: (t != 0.0).then(|| 100.0 * (e - t) / t),
    }
}

impl VerifyReport {
    /// The quantities of the last pass that fail the check at `tolerance_pct`.
    pub fn failures(&self, tolerance_pct: f64) -> Vec<String> {
        let mut out = Vec::new();
        for m in self.methods.iter().chain(&self.accelerometer.methods) {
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

    /// A human-readable table, like the paper's section 3, then the accelerometers'.
    pub fn to_text(&self) -> String {
        use std::fmt::Write;
        let mut s = String::new();
        // A sequence point's methods run other solvers than the configured one: name each.
        let solvers = if self.methods.iter().all(|m| m.solver == self.solver) {
            format!("solver {}", self.solver)
        } else {
            let each: Vec<String> = self
                .methods
                .iter()
                .map(|m| format!("{} {}", m.method, m.solver))
                .collect();
            format!("method and solver: {}", each.join(", "))
        };
        let _ = writeln!(s, "fogcal verify: {} (noiseless), {solvers}", self.config);
        // Noise levels alone do not change a noiseless run: name the point only for other axes.
        if !self.axes.is_empty() {
            let axes: Vec<String> = self
                .axes
                .iter()
                .map(|(c, v)| format!("{c} = {v}"))
                .collect();
            let _ = writeln!(
                s,
                "grid point {} of 0..{}: {} (--point K verifies another)",
                self.point,
                self.points,
                axes.join(", ")
            );
        }
        write_methods(&mut s, &self.methods, "", (6, 22));
        write_max(
            &mut s,
            "max |relative error| of the last pass:",
            &self.max_abs_rel_error_pct,
        );
        let acc = &self.accelerometer;
        if !acc.methods.is_empty() {
            let _ = writeln!(
                s,
                "\naccelerometers (noiseless, truth: {}{})",
                acc.truth,
                if acc.truth == TRUTH_BUILT_IN {
                    ", the configuration has no [truth.accelerometer]"
                } else {
                    ""
                }
            );
            write_methods(&mut s, &acc.methods, "accelerometers, ", (8, 24));
            write_max(
                &mut s,
                "max |relative error| of the accelerometers' last pass:",
                &acc.max_abs_rel_error_pct,
            );
        }
        s
    }
}

/// Every pass of `methods` as a table, the names and the values (truth, estimate) in columns
/// `widths` wide.
fn write_methods(
    s: &mut String,
    methods: &[MethodReport],
    heading: &str,
    (name_width, value_width): (usize, usize),
) {
    use std::fmt::Write;
    for m in methods {
        for p in &m.passes {
            let _ = writeln!(s, "\n{heading}method {}, pass {}", m.method.name(), p.pass);
            let _ = writeln!(
                s,
                "  {:<name_width$} {:>value_width$} {:>value_width$} {:>12} {:>14}",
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
                    "  {:<name_width$} {:>value_width$} {:>value_width$} {:>+12.3e} {:>14}",
                    q.quantity.name(),
                    format!("{:.10e}{unit}", q.truth),
                    format!("{:.10e}{unit}", q.estimate),
                    q.abs_error,
                    rel
                );
            }
        }
    }
}

/// The largest errors per method under `title`.
fn write_max(s: &mut String, title: &str, max: &std::collections::BTreeMap<String, f64>) {
    use std::fmt::Write;
    let _ = writeln!(s, "\n{title}");
    for (m, v) in max {
        let _ = writeln!(s, "  {m:<12} {v:.3e} %");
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
        let a = serde_json::to_string(&verify(&plain, 0).unwrap()).unwrap();
        let b = serde_json::to_string(&verify(&colored, 0).unwrap()).unwrap();
        assert_eq!(a, b);
    }
}
