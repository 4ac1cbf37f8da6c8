//! Per-unit results as table rows: the step "per-task results -> aggregation" of the data flow.
//! Rows come out sorted by the tables' keys ([`crate::store::tables::RUNS_KEY`], [`crate::store::tables::ESTIMATES_KEY`]).
//! The schema itself belongs to [`crate::store::tables`].
//!
//! Units in the rows: drifts rad/s in navigation axes (north, up, east) -- the *total* identified
//! gyro drift, the compensation of the pass undone; `truth`, `estimate` and `abs_error` in the
//! units of `fogcal verify` (scale factors dimensionless, biases deg/h, angles deg);
//! `rel_error = (estimate - truth) / truth` as a fraction (null where the truth is 0). The
//! accelerometer quantities (issue 16, with `[truth.accelerometer]` only) are in micro-g, ppm
//! and arcsec.

use crate::config::AxisValue;
use crate::config::Config;
use crate::model::coefficients::Quantity;
use crate::model::experiment::{Experiment, PassOutcome, UnitNoise};
use crate::model::spec::Method;
use crate::store::tables::{EstimateRow, RunRow, by_spelling};

/// What every row of one unit repeats: its key columns and its grid point's settings.
struct UnitColumns {
    sigma_index: u32,
    sigma_rad_s: f64,
    arw_rad_sqrt_s: f64,
    seed: u32,
    axes: Vec<(String, AxisValue)>,
    yaw_reset: bool,
}

/// The rows of one finished unit, for the configured methods and every evaluated solver.
pub fn rows(
    exp: &Experiment,
    cfg: &Config,
    u: &UnitNoise,
    passes: &[PassOutcome],
) -> (Vec<RunRow>, Vec<EstimateRow>) {
    let point = &cfg.points[u.sigma_index as usize];
    let unit = UnitColumns {
        sigma_index: u.sigma_index,
        sigma_rad_s: point.level.sigma_rad_s,
        arw_rad_sqrt_s: point.level.arw_rad_sqrt_s,
        seed: u.seed,
        axes: cfg.axis_columns(u.sigma_index as usize),
        yaw_reset: point.spec.yaw_reset,
    };
    let mut runs = Vec::new();
    let mut estimates = Vec::new();
    for p in passes {
        for &method in &point.spec.methods {
            runs.extend(run_rows(exp, &unit, p, method));
            estimates.extend(estimate_rows(exp, &unit, p, method));
        }
    }
    // Sorted by the tables' keys within the unit, so that the final tables are the checkpoints
    // concatenated in unit order: a streaming merge, with no sort over the whole sweep.
    // Method and solver sort by their spellings (which is also the model's order), the
    // quantities in the model's order (dk_x .. D_xz, then v_xy .. v_zy), not as strings.
    runs.sort_by(|a, b| {
        (a.pass, a.orientation)
            .cmp(&(b.pass, b.orientation))
            .then_with(|| by_spelling(a.method, b.method))
    });
    estimates.sort_by(|a, b| {
        a.pass
            .cmp(&b.pass)
            .then_with(|| by_spelling(a.method, b.method))
            .then_with(|| by_spelling(a.solver, b.solver))
            .then(a.quantity.cmp(&b.quantity))
    });
    (runs, estimates)
}

/// The `runs` rows of one pass and method: one per orientation.
fn run_rows(exp: &Experiment, unit: &UnitColumns, p: &PassOutcome, method: Method) -> Vec<RunRow> {
    let mp = p.method(method);
    p.orientations
        .iter()
        .enumerate()
        .map(|(k, o)| {
            let drift = exp.orientations()[k].c_b_n * o.drift(method).total_body;
            let fit = match method {
                Method::Paper => Some(o.fit_residual_rms),
                Method::Traditional | Method::Kalman => None,
            };
            RunRow {
                sigma_index: unit.sigma_index,
                sigma_rad_s: unit.sigma_rad_s,
                arw_rad_sqrt_s: unit.arw_rad_sqrt_s,
                seed: unit.seed,
                pass: p.pass,
                orientation: o.orientation,
                method,
                drift_n_rad_s: drift[0],
                drift_up_rad_s: drift[1],
                drift_e_rad_s: drift[2],
                s_d: mp.s_d[k],
                fit_rms_dv_e_m_s: fit.map(|f| f[0]),
                fit_rms_att_n_rad: fit.map(|f| f[1]),
                fit_rms_dv_n_m_s: fit.map(|f| f[2]),
                fit_rms_att_e_rad: fit.map(|f| f[3]),
                fit_rms_dr_n_m: fit.map(|f| f[4]),
                fit_rms_dr_e_m: fit.map(|f| f[5]),
                fit_rms_att_up_rad: fit.filter(|_| !unit.yaw_reset).map(|f| f[6]),
                axes: unit.axes.clone(),
            }
        })
        .collect()
}

/// The `estimates` rows of one pass and method: one per solver and quantity it determines, and
/// with accelerometer errors in the truth the twelve accelerometer quantities under every solver
/// too. The accelerometer fit is one least squares whatever the gyro solver, so within a pass
/// these rows are the same under every solver: they sit beside each solver's gyro rows so that
/// every selection by solver (`summary`, `plot`, `report`, `compare`) has them.
fn estimate_rows(
    exp: &Experiment,
    unit: &UnitColumns,
    p: &PassOutcome,
    method: Method,
) -> Vec<EstimateRow> {
    let truth = exp.truth();
    let accelerometers = exp
        .accelerometer_truth()
        .zip(p.accelerometer_estimate(method));
    let mut rows = Vec::new();
    for est in &p.method(method).estimates {
        let row = |q: Quantity, truth: f64, estimate: f64| {
            let q_unit = q.unit();
            let (t, e) = (q_unit.from_internal(truth), q_unit.from_internal(estimate));
            EstimateRow {
                sigma_index: unit.sigma_index,
                sigma_rad_s: unit.sigma_rad_s,
                arw_rad_sqrt_s: unit.arw_rad_sqrt_s,
                seed: unit.seed,
                pass: p.pass,
                method,
                solver: est.solver,
                quantity: q,
                truth: t,
                estimate: e,
                abs_error: e - t,
                rel_error: (t != 0.0).then(|| (e - t) / t),
                axes: unit.axes.clone(),
            }
        };
        for &q in est.solver.quantities() {
            let e = est.value(q).expect("solver determines its quantities");
            rows.push(row(q, truth.value(q), e));
        }
        if let Some((acc_truth, acc_est)) = accelerometers {
            for q in Quantity::ACCELEROMETER {
                rows.push(row(q, acc_truth.errors.value(q), acc_est.value(q)));
            }
        }
    }
    rows
}
