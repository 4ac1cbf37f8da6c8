//! The prediction of every grid point of a sweep: `fogcal predict`, and the prediction columns
//! that `fogcal run` adds to `summary.parquet`.
//!
//! For each grid point, pass, method, solver and quantity: the first-order standard deviation
//! of the estimate ([`crate::model::prediction`]) and the Cramér-Rao bound
//! ([`crate::model::bound`]), in the units of the tables (scale factors dimensionless, biases
//! deg/h, angles deg), and relative to the truth.
//!
//! Grid points that differ only in their noise (white level, noise model, seeds) share their
//! linearised chain: it is computed once per distinct experiment and serves all of them. The
//! expensive part (one backward pass per pass and orientation) runs in batches of orientations,
//! one per vector lane at the CPU's widest width, on rayon's pool.

use crate::config::AxisValue;
use rayon::prelude::*;

use crate::config::Config;
use crate::model::coefficients::Quantity;
use crate::model::lanes::Width;
use crate::model::names::Named;
use crate::model::noise::NoiseModel;
use crate::model::polyfit::Fits;
use crate::model::prediction::covariance::correlation_times;
use crate::model::prediction::{Plan, PredictError, QuantityPrediction};
use crate::model::spec::ExperimentSpec;
use crate::store::tables::PredictedRow;

/// Why the prediction of a sweep failed.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("grid point {point}: {source}")]
pub struct PointError {
    /// Index of the grid point (`sigma_index`).
    pub point: usize,
    /// Why it failed.
    #[source]
    pub source: PredictError,
}

/// The experiment without what only the noise of its units changes: grid points with the same
/// key share the linearised chain.
fn chain_key(spec: &ExperimentSpec) -> ExperimentSpec {
    ExperimentSpec {
        noise_model: NoiseModel::white(),
        master_seed: 0,
        common_random_numbers: false,
        ..spec.clone()
    }
}

/// The predictions of every grid point, pass, method, solver and quantity of `cfg`, sorted by
/// the keys of `predicted.parquet`.
pub fn predict(cfg: &Config) -> Result<Vec<PredictedRow>, PointError> {
    let mut rows = Vec::new();
    let mut fits = Fits::default();
    for group in groups(cfg) {
        for point in predict_group(cfg, &group, &mut fits, Width::detect())? {
            rows.extend(point?);
        }
    }
    let key = |r: &PredictedRow| {
        (
            r.sigma_index,
            r.pass,
            r.method.spelling(),
            r.solver.spelling(),
            r.quantity,
        )
    };
    rows.sort_by(|a, b| key(a).cmp(&key(b)));
    Ok(rows)
}

/// The predictions for the summary of a run: those of [`predict`], leaving out the grid points
/// whose noiseless chain cannot be computed (their summary rows get null prediction columns).
pub fn summary_predictions(cfg: &Config) -> Vec<PredictedRow> {
    summary_predictions_with(cfg, &mut Fits::default(), Width::detect())
}

/// [`summary_predictions`] beside the sweep's own units: the polynomial fits from `fits` (the
/// experiments', [`crate::engine::plan::experiments_with_fits`]) and the kernels at the sweep's
/// `width` (the same bits at every width).
pub fn summary_predictions_with(cfg: &Config, fits: &mut Fits, width: Width) -> Vec<PredictedRow> {
    groups(cfg)
        .iter()
        .filter_map(|g| predict_group(cfg, g, fits, width).ok())
        .flatten()
        .filter_map(Result::ok)
        .flatten()
        .collect()
}

/// The grid points of the static scheme, grouped by [`chain_key`], in grid order. The
/// prediction linearises the static chain; a table sequence's filter reports its own std
/// (`filter_std`), so its grid points have no prediction.
fn groups(cfg: &Config) -> Vec<Vec<usize>> {
    let mut keys: Vec<ExperimentSpec> = Vec::new();
    let mut groups: Vec<Vec<usize>> = Vec::new();
    for (i, p) in cfg.points.iter().enumerate() {
        if p.spec.sequence.is_some() {
            continue;
        }
        let key = chain_key(&p.spec);
        match keys.iter().position(|k| *k == key) {
            Some(g) => groups[g].push(i),
            None => {
                keys.push(key);
                groups.push(vec![i]);
            }
        }
    }
    groups
}

/// The predictions of the grid points `points` (one linearised chain): an error of the chain
/// fails them all, an error of one point (its noise) only that point.
fn predict_group(
    cfg: &Config,
    points: &[usize],
    fits: &mut Fits,
    width: Width,
) -> Result<Vec<Result<Vec<PredictedRow>, PointError>>, PointError> {
    let first = points[0];
    let err = |point: usize| move |source| PointError { point, source };
    let plan = Plan::with_fits(&cfg.points[first].spec, fits).map_err(err(first))?;
    let models: Vec<NoiseModel> = points
        .iter()
        .map(|&i| cfg.points[i].spec.noise_model)
        .collect();
    let taus = correlation_times(&models);
    let batches = plan
        .orientation_batches(width)
        .into_par_iter()
        .map(|ks| plan.batch_sums(ks, &taus))
        .collect::<Result<Vec<_>, _>>()
        .map_err(err(first))?;
    let basis = plan.basis(batches.into_iter().flatten().collect(), &taus);
    Ok(points
        .iter()
        .map(|&i| {
            let point = &cfg.points[i];
            let axes = cfg.axis_columns(i);
            let predictions = plan
                .predict(&basis, point.level.sigma_rad_s, &point.spec.noise_model)
                .map_err(err(i))?;
            Ok(predictions.iter().map(|q| row(cfg, i, &axes, q)).collect())
        })
        .collect())
}

/// A prediction in the units of the tables.
fn row(
    cfg: &Config,
    point: usize,
    axes: &[(String, AxisValue)],
    q: &QuantityPrediction,
) -> PredictedRow {
    let level = cfg.points[point].level;
    let unit = q.quantity.unit();
    let truth = unit.from_internal(q.truth);
    let std = unit.from_internal(q.std);
    let bound = q.bound.map(|b| unit.from_internal(b));
    let relative = |x: f64| (truth != 0.0).then(|| x / truth.abs());
    PredictedRow {
        sigma_index: point as u32,
        sigma_rad_s: level.sigma_rad_s,
        arw_rad_sqrt_s: level.arw_rad_sqrt_s,
        pass: q.pass,
        method: q.method,
        solver: q.solver,
        quantity: q.quantity,
        truth,
        abs_error_std_predicted: std,
        rel_error_std_predicted: relative(std),
        abs_error_std_bound: bound,
        rel_error_std_bound: bound.and_then(relative),
        axes: axes.to_vec(),
    }
}

/// The text table of `fogcal predict`: one block per (method, solver) of the last pass, a row
/// per grid point, a column per quantity; each cell the predicted standard deviation of the
/// relative error in percent and, in parentheses, its Cramér-Rao bound (`abs` and the absolute
/// values, in the quantity's unit, where the truth is 0).
pub fn to_text(cfg: &Config, rows: &[PredictedRow]) -> String {
    use std::collections::BTreeSet;
    use std::fmt::Write;
    let Some(pass) = rows.iter().map(|r| r.pass).max() else {
        return String::new();
    };
    let last: Vec<&PredictedRow> = rows.iter().filter(|r| r.pass == pass).collect();
    let blocks: BTreeSet<(&str, &str)> = last
        .iter()
        .map(|r| (r.method.spelling(), r.solver.spelling()))
        .collect();
    let mut out = String::new();
    for (method, solver) in blocks {
        let block: Vec<&&PredictedRow> = last
            .iter()
            .filter(|r| r.method.spelling() == method && r.solver.spelling() == solver)
            .collect();
        let quantities: Vec<Quantity> = Quantity::ALL
            .into_iter()
            .filter(|q| block.iter().any(|r| r.quantity == *q))
            .collect();
        let _ = writeln!(
            out,
            "\nmethod {method}, solver {solver}, pass {pass}: predicted std of the relative error, % (Cramer-Rao bound)"
        );
        let _ = write!(out, "{:>11}", "sigma rad/s");
        for a in &cfg.axes {
            let _ = write!(out, " {:>12}", a.column());
        }
        for q in &quantities {
            let _ = write!(out, " {:>21}", q.spelling());
        }
        let _ = writeln!(out);
        for (i, point) in cfg.points.iter().enumerate() {
            let _ = write!(out, "{:>11.3e}", point.level.sigma_rad_s);
            for v in &point.axis_values {
                let _ = match v {
                    AxisValue::Number(x) => write!(out, " {x:>12.4e}"),
                    AxisValue::Bool(b) => write!(out, " {b:>12}"),
                    AxisValue::Text(t) => write!(out, " {t:>12}"),
                };
            }
            for q in &quantities {
                let r = block
                    .iter()
                    .find(|r| r.sigma_index == i as u32 && r.quantity == *q);
                let fmt = |x: Option<f64>, scale: f64| {
                    x.map_or("-".into(), |x| format!("{:.2e}", x * scale))
                };
                let text = match r {
                    Some(r) if r.rel_error_std_predicted.is_some() => format!(
                        "{} ({})",
                        fmt(r.rel_error_std_predicted, 100.0),
                        fmt(r.rel_error_std_bound, 100.0)
                    ),
                    Some(r) => format!(
                        "abs {} ({})",
                        fmt(Some(r.abs_error_std_predicted), 1.0),
                        fmt(r.abs_error_std_bound, 1.0)
                    ),
                    None => "-".into(),
                };
                let _ = write!(out, " {text:>21}");
            }
            let _ = writeln!(out);
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::config::{PAPER_TOML, RawConfig, RawGrid};
    use crate::engine::plan::experiments_with_fits;

    /// Issue 18: the predictions beside a sweep's units take the experiments' polynomial fits
    /// (they set up none of their own) and are the rows computed on their own, at any width.
    #[test]
    fn predictions_beside_a_sweep_share_its_fits_and_rows() {
        let mut raw: RawConfig = toml::from_str(PAPER_TOML).unwrap();
        raw.run.autonomous_s = 60.0;
        raw.imu.rate_hz = 20.0;
        raw.noise.sigma_rad_s = Some(RawGrid::List(vec![1e-8, 1e-7]));
        let cfg = Config::validate(raw).unwrap();
        let alone = summary_predictions(&cfg);
        assert!(!alone.is_empty());
        let mut fits = Fits::default();
        experiments_with_fits(&cfg, &mut fits).unwrap();
        let set_up = fits.len();
        assert!(set_up > 0);
        // Given none, the predictions set up their fits in the set they are given: the ones
        // the experiments set up, as many.
        let mut own = Fits::default();
        assert_eq!(
            summary_predictions_with(&cfg, &mut own, Width::detect()),
            alone
        );
        assert_eq!(own.len(), set_up);
        for width in Width::ALL {
            let beside = summary_predictions_with(&cfg, &mut fits, width);
            assert_eq!(fits.len(), set_up, "no fit set up again at {width:?}");
            assert_eq!(beside, alone, "{width:?}");
        }
    }
}
