//! Per-unit results as table rows: the step "per-task results -> aggregation" of the data flow.
//! Rows come out sorted by the tables' keys ([`crate::store::tables::RUNS_KEY`], [`crate::store::tables::ESTIMATES_KEY`]).
//! The schema itself belongs to [`crate::store::tables`].
//!
//! Units in the rows: drifts rad/s in navigation axes (north, up, east) -- the *total* identified
//! gyro drift, the compensation of the pass undone; `truth`, `estimate` and `abs_error` in the
//! units of `fogcal verify` (scale factors dimensionless, biases deg/h, angles deg);
//! `rel_error = (estimate - truth) / truth` as a fraction (null where the truth is 0). The
//! accelerometer quantities (issue 16, with `[truth.accelerometer]` only) are in micro-g, ppm
//! and arcsec. On a table sequence (issue 17) the traditional method's `runs` rows are its dwell
//! positions (`orientation` = the position, from 1); the filter (method `kalman`, solver
//! `filter`) has no `runs` rows, and its `estimates` rows carry its own std (`filter_std`).

use nalgebra::Vector3;

use crate::config::AxisValue;
use crate::config::Config;
use crate::model::accelerometer::{AccelerometerErrors, AccelerometerTruth};
use crate::model::calibration::{Estimate, Solver};
use crate::model::chain::{Chain, UnitOutcome};
use crate::model::coefficients::{GyroErrors, Quantity};
use crate::model::experiment::{Experiment, PassOutcome, UnitNoise};
use crate::model::sequence_experiment::{SequenceExperiment, SequencePass};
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
    chain: &Chain,
    cfg: &Config,
    u: &UnitNoise,
    outcome: &UnitOutcome,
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
    match (chain, outcome) {
        (Chain::Static(exp), UnitOutcome::Static(passes)) => {
            for p in passes {
                for &method in &point.spec.methods {
                    runs.extend(run_rows(exp, &unit, p, method));
                    estimates.extend(estimate_rows(exp, &unit, p, method));
                }
            }
        }
        (Chain::Sequence(seq), UnitOutcome::Sequence(passes)) => {
            for p in passes {
                for &method in &point.spec.methods {
                    if method == Method::Traditional {
                        runs.extend(dwell_rows(seq, &unit, p));
                    }
                    estimates.extend(sequence_estimate_rows(seq, &unit, p, method));
                }
            }
        }
        _ => unreachable!("a unit's outcome comes from its own grid point's chain"),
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
            let fit = match method {
                Method::Paper => Some(o.fit_residual_rms),
                Method::Traditional | Method::Kalman => None,
            };
            run_row(
                unit,
                p.pass,
                o.orientation,
                method,
                exp.orientations()[k].c_b_n * o.drift(method).total_body,
                mp.s_d[k],
                fit,
            )
        })
        .collect()
}

/// The `runs` rows of the traditional method on a sequence's dwells: one per dwell position
/// (`orientation` = the position, from 1), without fit diagnostics.
fn dwell_rows(seq: &SequenceExperiment, unit: &UnitColumns, p: &SequencePass) -> Vec<RunRow> {
    let d = &p.traditional;
    seq.positions()
        .iter()
        .zip(&d.drifts_body)
        .zip(&d.s_d)
        .enumerate()
        .map(|(k, ((o, drift), &s_d))| {
            run_row(
                unit,
                p.pass,
                k as u32 + 1,
                Method::Traditional,
                o.c_b_n * drift,
                s_d,
                None,
            )
        })
        .collect()
}

fn run_row(
    unit: &UnitColumns,
    pass: u32,
    orientation: u32,
    method: Method,
    drift_nav: Vector3<f64>,
    s_d: f64,
    fit: Option<[f64; 7]>,
) -> RunRow {
    RunRow {
        sigma_index: unit.sigma_index,
        sigma_rad_s: unit.sigma_rad_s,
        arw_rad_sqrt_s: unit.arw_rad_sqrt_s,
        seed: unit.seed,
        pass,
        orientation,
        method,
        drift_n_rad_s: drift_nav[0],
        drift_up_rad_s: drift_nav[1],
        drift_e_rad_s: drift_nav[2],
        s_d,
        fit_rms_dv_e_m_s: fit.map(|f| f[0]),
        fit_rms_att_n_rad: fit.map(|f| f[1]),
        fit_rms_dv_n_m_s: fit.map(|f| f[2]),
        fit_rms_att_e_rad: fit.map(|f| f[3]),
        fit_rms_dr_n_m: fit.map(|f| f[4]),
        fit_rms_dr_e_m: fit.map(|f| f[5]),
        fit_rms_att_up_rad: fit.filter(|_| !unit.yaw_reset).map(|f| f[6]),
        axes: unit.axes.clone(),
    }
}

/// One `estimates` row, values in internal units converted to the quantity's unit.
struct Estimated {
    pass: u32,
    method: Method,
    solver: Solver,
    quantity: Quantity,
    truth: f64,
    estimate: f64,
    filter_std: Option<f64>,
}

impl Estimated {
    fn row(self, unit: &UnitColumns) -> EstimateRow {
        let q_unit = self.quantity.unit();
        let (t, e) = (
            q_unit.from_internal(self.truth),
            q_unit.from_internal(self.estimate),
        );
        EstimateRow {
            sigma_index: unit.sigma_index,
            sigma_rad_s: unit.sigma_rad_s,
            arw_rad_sqrt_s: unit.arw_rad_sqrt_s,
            seed: unit.seed,
            pass: self.pass,
            method: self.method,
            solver: self.solver,
            quantity: self.quantity,
            truth: t,
            estimate: e,
            abs_error: e - t,
            rel_error: (t != 0.0).then(|| (e - t) / t),
            filter_std: self.filter_std.map(|s| q_unit.from_internal(s)),
            axes: unit.axes.clone(),
        }
    }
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
    let accelerometers = exp
        .accelerometer_truth()
        .zip(p.accelerometer_estimate(method));
    p.method(method)
        .estimates
        .iter()
        .flat_map(|est| drift_solver_rows(unit, p.pass, method, est, exp.truth(), accelerometers))
        .collect()
}

/// The rows of one drift solver's estimate (and the accelerometers beside it).
fn drift_solver_rows(
    unit: &UnitColumns,
    pass: u32,
    method: Method,
    est: &Estimate,
    truth: &GyroErrors,
    accelerometers: Option<(&AccelerometerTruth, &AccelerometerErrors)>,
) -> Vec<EstimateRow> {
    let at = |quantity: Quantity, truth: f64, estimate: f64| {
        Estimated {
            pass,
            method,
            solver: est.solver,
            quantity,
            truth,
            estimate,
            filter_std: None,
        }
        .row(unit)
    };
    let mut rows: Vec<EstimateRow> = est
        .solver
        .quantities()
        .iter()
        .map(|&q| {
            let e = est.value(q).expect("solver determines its quantities");
            at(q, truth.value(q), e)
        })
        .collect();
    if let Some((acc_truth, acc_est)) = accelerometers {
        for q in Quantity::ACCELEROMETER {
            rows.push(at(q, acc_truth.errors.value(q), acc_est.value(q)));
        }
    }
    rows
}

/// The `estimates` rows of one pass of a sequence: the traditional method's per drift solver
/// (as on the static scheme), or the filter's (solver `filter`), with its own std.
fn sequence_estimate_rows(
    seq: &SequenceExperiment,
    unit: &UnitColumns,
    p: &SequencePass,
    method: Method,
) -> Vec<EstimateRow> {
    let acc_truth = seq.accelerometer_truth();
    match method {
        Method::Traditional => p
            .traditional
            .estimates
            .iter()
            .flat_map(|est| {
                drift_solver_rows(
                    unit,
                    p.pass,
                    method,
                    est,
                    seq.truth(),
                    acc_truth.map(|t| (t, &p.traditional.accelerometer)),
                )
            })
            .collect(),
        Method::Kalman => {
            let k = &p.kalman;
            let gyro = Quantity::GYRO
                .iter()
                .map(|&q| (q, seq.truth().value(q), k.gyro.value(q)));
            let acc = acc_truth.into_iter().flat_map(|t| {
                Quantity::ACCELEROMETER
                    .iter()
                    .map(|&q| (q, t.errors.value(q), k.accelerometer.value(q)))
            });
            gyro.chain(acc)
                .map(|(quantity, truth, estimate)| {
                    Estimated {
                        pass: p.pass,
                        method,
                        solver: Solver::Filter,
                        quantity,
                        truth,
                        estimate,
                        filter_std: k.std_of(quantity),
                    }
                    .row(unit)
                })
                .collect()
        }
        Method::Paper => unreachable!("the paper's method does not run on a sequence"),
    }
}
