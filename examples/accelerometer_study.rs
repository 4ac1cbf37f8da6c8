//! The accelerometer study of issue 16 (`docs/studies/accelerometers.md`).
//!
//! Usage: `accelerometer_study SWEEP.toml` (a sweep with `[truth.accelerometer]`, e.g.
//! `sweeps/accelerometers.toml`). For every white-noise level of the sweep and every seed it runs
//! the unit twice on the same gyro draws: with the sweep's accelerometer truth and with ideal
//! accelerometers, and prints per method and pass
//! * the induced gyro-estimate error: the rms over seeds of the difference of the estimates
//!   with accelerometer errors and with ideal ones, for the 12 coefficients of the vector
//!   solver and the nine of the closed forms, relative to the truth;
//! * the accelerometer identification error: the rms over seeds of (estimate - truth) of each of
//!   the 12 accelerometer coefficients, in micro-g, ppm and arcsec.
//!
//! Then the velocity random walk alone (ideal gyros, no accelerometer coefficients) at 1x and
//! 2x the sweep's VRW, on the same draws: the spread of the accelerometer estimates doubles.
//! Markdown output.
use std::path::Path;

use fogcal::config::Config;
use fogcal::model::accelerometer::{
    AccelerometerErrors, AccelerometerTruth, COEFFICIENT_NAMES, STANDARD_GRAVITY_M_S2,
};
use fogcal::model::calibration::Solver;
use fogcal::model::coefficients::{GyroErrors, Quantity};
use fogcal::model::experiment::{Experiment, PassOutcome, UnitNoise};
use fogcal::model::spec::{ExperimentSpec, Method};

fn units(spec: &ExperimentSpec, sigma: f64, sigma_index: u32, seeds: u32) -> Vec<Vec<PassOutcome>> {
    let exp = Experiment::new(spec).expect("experiment");
    (0..seeds)
        .map(|seed| {
            exp.run_unit(&UnitNoise {
                sigma_index,
                sigma_rad_s: sigma,
                seed,
            })
            .expect("unit")
        })
        .collect()
}

fn gyro(p: &PassOutcome, m: Method, s: Solver, q: Quantity) -> f64 {
    p.method(m)
        .estimate(s)
        .and_then(|e| e.value(q))
        .unwrap_or(f64::NAN)
}

/// The accelerometer coefficients in display units: micro-g, ppm, arcsec.
fn display(e: &AccelerometerErrors) -> [f64; 12] {
    let v = e.values();
    std::array::from_fn(|i| match i {
        0..3 => v[i] / (1e-6 * STANDARD_GRAVITY_M_S2),
        3..6 => v[i] * 1e6,
        _ => v[i].to_degrees() * 3600.0,
    })
}

fn rms(x: impl Iterator<Item = f64>) -> f64 {
    let v: Vec<f64> = x.collect();
    (v.iter().map(|x| x * x).sum::<f64>() / v.len() as f64).sqrt()
}

fn accelerometer_table(title: &str, runs: &[Vec<PassOutcome>], truth: &AccelerometerErrors) {
    println!("\n{title}\n");
    println!("| method | pass | {} |", COEFFICIENT_NAMES.join(" | "));
    println!("|---|---|{}", "---|".repeat(12));
    let t = display(truth);
    for (mi, m) in Method::ALL.iter().enumerate() {
        for pass in 0..runs[0].len() {
            let cells: Vec<String> = (0..12)
                .map(|i| {
                    let r = rms(runs.iter().map(|u| {
                        display(&u[pass].accelerometer.expect("accelerometers")[mi])[i] - t[i]
                    }));
                    format!("{r:.3e}")
                })
                .collect();
            println!("| {m} | {pass} | {} |", cells.join(" | "));
        }
    }
}

fn main() {
    let path = std::env::args()
        .nth(1)
        .expect("usage: accelerometer_study SWEEP.toml");
    let config = Config::from_file(Path::new(&path)).expect("sweep");
    let seeds = config.seeds;
    for (index, point) in config.points.iter().enumerate() {
        let spec = &point.spec;
        let truth: AccelerometerTruth = spec.accelerometer.expect("[truth.accelerometer]");
        let sigma = point.level.sigma_rad_s;
        let with = units(spec, sigma, index as u32, seeds);
        let ideal = units(
            &ExperimentSpec {
                accelerometer: None,
                ..spec.clone()
            },
            sigma,
            index as u32,
            seeds,
        );
        println!("\n## gyro sigma = {sigma:e} rad/s, {seeds} seeds\n");
        println!("Induced gyro-estimate error, rms over seeds of (with - ideal) / |truth|:\n");
        println!("| method | solver | pass | worst quantity | worst | median |");
        println!("|---|---|---|---|---|---|");
        let g: &GyroErrors = &spec.truth;
        for m in Method::ALL {
            for s in [Solver::ClosedForm, Solver::Vector] {
                for pass in 0..with[0].len() {
                    let qs: &[Quantity] = if s == Solver::Vector {
                        &Quantity::GYRO
                    } else {
                        &Quantity::SCALAR
                    };
                    let mut rel: Vec<(f64, Quantity)> =
                        qs.iter()
                            .filter(|&&q| g.value(q) != 0.0)
                            .map(|&q| {
                                let r = rms(with.iter().zip(&ideal).map(|(a, b)| {
                                    gyro(&a[pass], m, s, q) - gyro(&b[pass], m, s, q)
                                }));
                                (r / g.value(q).abs(), q)
                            })
                            .collect();
                    rel.sort_by(|a, b| a.0.total_cmp(&b.0));
                    let (worst, q) = rel[rel.len() - 1];
                    let median = rel[rel.len() / 2].0;
                    println!("| {m} | {s} | {pass} | {q} | {worst:.2e} | {median:.2e} |");
                }
            }
        }
        accelerometer_table(
            "Accelerometer identification error, rms over seeds of (estimate - truth), micro-g / ppm / arcsec:",
            &with,
            &truth.errors,
        );
    }
    // Velocity random walk alone: ideal gyros, zero accelerometer coefficients.
    let mut spec = config.points[0].spec.clone();
    spec.truth = GyroErrors::zero();
    let base = spec.accelerometer.expect("[truth.accelerometer]");
    for factor in [1.0, 2.0] {
        spec.accelerometer = Some(AccelerometerTruth {
            errors: AccelerometerErrors::zero(),
            vrw_m_s_sqrt_s: base.vrw_m_s_sqrt_s.map(|v| v * factor),
        });
        let runs = units(&spec, 0.0, 0, seeds);
        accelerometer_table(
            &format!("VRW alone, {factor} x the sweep's VRW, rms error:"),
            &runs,
            &AccelerometerErrors::zero(),
        );
        let worst_gyro = Method::ALL
            .iter()
            .map(|&m| {
                let r = Quantity::GYRO
                    .iter()
                    .map(|&q| rms(runs.iter().map(|u| gyro(&u[1], m, Solver::Vector, q))))
                    .fold(0.0, f64::max);
                format!("{m}: {r:.2e}")
            })
            .collect::<Vec<_>>();
        println!(
            "\nlargest rms gyro estimate (truth 0), pass 1: {}",
            worst_gyro.join(", ")
        );
    }
}
