//! Tests of the sequence experiment against independent truths: the table's closed-form
//! attitudes, noiseless recovery of two truths, the filter's consistency over seeds,
//! determinism and the refusals.

use nalgebra::{DVector, Matrix3, Vector3};

use super::*;
use crate::model::coefficients::Misalignment;
use crate::model::noise::{GaussMarkov, NoiseModel};
use crate::model::spec::{FilterSpec, SequenceSpec, test_spec};
use crate::model::table_sequence::{TableSequence, TurnProfile};
use crate::model::units::{arcsec_to_rad, deg_per_h_to_rad_per_s, deg_to_rad};

/// A 19-position specification: `rate_hz`, turns at `turn_deg_s`, dwells of `dwell_s`, the
/// filter's interval `interval_s`, `passes` passes.
fn nineteen_spec(
    rate_hz: f64,
    turn_deg_s: f64,
    dwell_s: f64,
    interval_s: f64,
    passes: u32,
) -> ExperimentSpec {
    let mut spec = test_spec(10.0);
    spec.rate_hz = rate_hz;
    spec.sequence = Some(SequenceSpec {
        sequence: TableSequence::nineteen_position(
            TableSequence::nineteen_position_start(),
            deg_to_rad(turn_deg_s),
            dwell_s,
            TurnProfile::Smooth,
        ),
        filter: FilterSpec {
            measurement_interval_s: interval_s,
            priors: FilterPriors::default(),
        },
    });
    spec.methods = Method::SEQUENCE.to_vec();
    spec.iterations = passes - 1;
    spec.yaw_reset = false;
    spec
}

fn noise(sigma_rad_s: f64, seed: u32) -> UnitNoise {
    UnitNoise {
        sigma_index: 0,
        sigma_rad_s,
        seed,
    }
}

/// A navigation-grade gyro triad: ppm scale factors, 0.01 deg/h biases, arcsec misalignments.
fn navigation_grade_gyros() -> GyroErrors {
    GyroErrors {
        scale_factor: [20e-6, -15e-6, 35e-6],
        bias_rad_s: [0.01, -0.007, 0.004].map(deg_per_h_to_rad_per_s),
        misalignment_rad: Misalignment {
            xy: arcsec_to_rad(5.0),
            yx: arcsec_to_rad(-3.0),
            zx: arcsec_to_rad(2.0),
            xz: arcsec_to_rad(-6.0),
            yz: arcsec_to_rad(4.0),
            zy: arcsec_to_rad(-2.5),
        },
    }
}

/// A second accelerometer truth, unlike [`AccelerometerTruth::navigation_grade`]: tactical
/// biases (200-500 micro-g), 100-300 ppm, 20-60 arcsec.
fn tactical_accelerometers(vrw: f64) -> AccelerometerTruth {
    let ug = accelerometer::STANDARD_GRAVITY_M_S2 * 1e-6;
    AccelerometerTruth {
        errors: AccelerometerErrors {
            scale_factor: [300e-6, -100e-6, 200e-6],
            bias_m_s2: [-200.0 * ug, 500.0 * ug, 300.0 * ug],
            misalignment_rad: Misalignment {
                xy: arcsec_to_rad(-20.0),
                yx: arcsec_to_rad(40.0),
                zx: arcsec_to_rad(-60.0),
                xz: arcsec_to_rad(30.0),
                yz: arcsec_to_rad(-25.0),
                zy: arcsec_to_rad(50.0),
            },
        },
        vrw_m_s_sqrt_s: [vrw; 3],
    }
}

/// The true value of every quantity the filter reports.
fn true_values(exp: &SequenceExperiment) -> Vec<(Quantity, f64)> {
    let acc = exp
        .accelerometer_truth()
        .map_or(AccelerometerErrors::zero(), |a| a.errors);
    Quantity::GYRO
        .iter()
        .map(|&q| (q, exp.truth().value(q)))
        .chain(Quantity::ACCELEROMETER.iter().map(|&q| (q, acc.value(q))))
        .collect()
}

fn estimate_of(p: &SequencePass, q: Quantity) -> f64 {
    if Quantity::GYRO.contains(&q) {
        p.kalman.gyro.value(q)
    } else {
        p.kalman.accelerometer.value(q)
    }
}

/// The 24 totals of the truth in state order (`b_g`, `N_g`, `b_a`, `N_a`).
fn true_state(exp: &SequenceExperiment) -> DVector<f64> {
    let acc = exp
        .accelerometer_truth()
        .map_or(AccelerometerErrors::zero(), |a| a.errors);
    let mut x = DVector::zeros(24);
    let blocks = [
        (exp.truth().bias(), exp.truth().n_matrix()),
        (acc.bias(), acc.n_matrix()),
    ];
    for (k, (b, n)) in blocks.iter().enumerate() {
        for i in 0..3 {
            x[12 * k + i] = b[i];
            for j in 0..3 {
                x[12 * k + 3 + 3 * i + j] = n[(i, j)];
            }
        }
    }
    x
}

fn estimated_state(p: &SequencePass) -> DVector<f64> {
    let mut x = DVector::zeros(24);
    let blocks = [
        (p.kalman.gyro.bias(), p.kalman.gyro.n_matrix()),
        (
            p.kalman.accelerometer.bias(),
            p.kalman.accelerometer.n_matrix(),
        ),
    ];
    for (k, (b, n)) in blocks.iter().enumerate() {
        for i in 0..3 {
            x[12 * k + i] = b[i];
            for j in 0..3 {
                x[12 * k + 3 + 3 * i + j] = n[(i, j)];
            }
        }
    }
    x
}

#[test]
fn the_computer_follows_the_table_through_every_turn() {
    // Without sensor errors, and with the truth's errors compensated by the exact truth, the
    // computed attitude E C_t after each of the 18 turns equals the table's closed form
    // (after_each_turn) to round-off: the rate of every step changes, the compensation with
    // it.
    for (profile, exact_truth) in [
        (TurnProfile::Constant, false),
        (TurnProfile::Smooth, false),
        (TurnProfile::Smooth, true),
    ] {
        let mut spec = nineteen_spec(100.0, 9.0, 2.0, 0.1, 1);
        if let Some(s) = &mut spec.sequence {
            s.sequence = TableSequence::nineteen_position(
                TableSequence::nineteen_position_start(),
                deg_to_rad(9.0),
                2.0,
                profile,
            );
        }
        let mut used = SequenceEstimates::initial();
        if exact_truth {
            spec.accelerometer = Some(AccelerometerTruth::navigation_grade(0.0));
            used.kalman = spec.truth;
            used.kalman_accelerometer = spec.accelerometer.unwrap().errors;
        } else {
            spec.truth = GyroErrors::zero();
        }
        let exp = SequenceExperiment::new(&spec).unwrap();
        let table = TableMotion::new(&spec.sequence.as_ref().unwrap().sequence).unwrap();
        let ends: Vec<usize> = table.positions()[1..]
            .iter()
            .map(|p| (p.t0 * spec.rate_hz).round() as usize - 1)
            .collect();
        let mut computed = Vec::new();
        let mut worst_velocity: f64 = 0.0;
        exp.run_pass_observed(0, &noise(0.0, 0), &used, |k, nav| {
            worst_velocity = worst_velocity.max(nav.v_n.abs()).max(nav.v_e.abs());
            if ends.contains(&k) {
                computed.push(Matrix3::identity() + nav.attitude.matrix_minus_identity());
            }
        })
        .unwrap();
        // The computed attitude is C_c = E C_t with the table's attitude at the step's end.
        let after = table.after_each_turn();
        assert_eq!(computed.len(), 18);
        let mut worst: f64 = 0.0;
        for (k, (e, closed)) in computed.iter().zip(&after).enumerate() {
            let t_end = (ends[k] + 1) as f64 / spec.rate_hz;
            let c = e * table.attitude(t_end);
            worst = worst.max((c - closed.c_b_n).abs().max());
        }
        println!(
            "{profile:?}, compensated truth {exact_truth}: worst |C_computed - C_closed| after a turn {worst:e}, worst velocity error {worst_velocity:e} m/s"
        );
        assert!(worst < 1e-14, "{worst:e}");
        assert!(worst_velocity < 1e-12, "{worst_velocity:e}");
    }
}

/// The worst error of the filter's estimate over every quantity, relative to each true value
/// (to the largest true value of the sensor where the truth is zero, as the paper's D_yz).
fn worst_relative_error(exp: &SequenceExperiment, p: &SequencePass) -> (f64, Quantity) {
    let truth = true_values(exp);
    let largest = |gyro: bool| {
        truth
            .iter()
            .filter(|(q, _)| Quantity::GYRO.contains(q) == gyro)
            .map(|(_, t)| t.abs())
            .fold(0.0, f64::max)
    };
    truth
        .iter()
        .map(|&(q, t)| {
            let scale = if t != 0.0 {
                t.abs()
            } else {
                largest(Quantity::GYRO.contains(&q))
            };
            ((estimate_of(p, q) - t).abs() / scale, q)
        })
        .fold((0.0, Quantity::DkX), |a, b| if b.0 > a.0 { b } else { a })
}

/// Passes of the noiseless test: the first pass starts 2.3 % (or ppm) away; each further pass
/// shrinks the residual by the linearisation's relative error.
const PASSES: u32 = 5;

#[test]
fn noiseless_recovery_of_two_truths() {
    // Tolerance 1e-9 relative: at 20 Hz with a 0.5 s interval the worst error falls from
    // 4e2 (pass 0 of the paper's truth, whose first turns leave 0.04 rad of attitude error) to
    // 1.4, 1e-4, 1e-8 and 6e-12: the linearisation error shrinks quadratically with the
    // residual, down to a floor of round-off in the computed velocities amplified by the
    // problem's weakest direction (a common rotation of both triads about body x, vertical at
    // the start: the worst quantity is acc_v_zy; see tests/it/schemes.rs for the floor against
    // the sequence's length).
    // The paper's gyro truth (2.3 % scale factors) with a navigation-grade accelerometer triad
    // at 58 deg, and a navigation-grade gyro truth (ppm, 0.01 deg/h, arcsec) with tactical
    // accelerometers at -34 deg: with feedback, every one of the 27 quantities converges to
    // the truth.
    let cases = [
        (
            "paper gyros",
            58.0,
            None,
            Some(AccelerometerTruth::navigation_grade(0.0)),
        ),
        (
            "navigation-grade gyros",
            -34.0,
            Some(navigation_grade_gyros()),
            Some(tactical_accelerometers(0.0)),
        ),
    ];
    for (name, lat, gyros, acc) in cases {
        let mut spec = nineteen_spec(20.0, 9.0, 10.0, 0.5, PASSES);
        spec.site = crate::model::site::test_site(lat);
        if let Some(g) = gyros {
            spec.truth = g;
        }
        spec.accelerometer = acc;
        let exp = SequenceExperiment::new(&spec).unwrap();
        let passes = exp.run_unit(&noise(0.0, 0)).unwrap();
        for p in &passes {
            let (worst, q) = worst_relative_error(&exp, p);
            println!(
                "{name}: pass {}: worst relative error {worst:.3e} ({q})",
                p.pass
            );
        }
        let (worst, q) = worst_relative_error(&exp, passes.last().unwrap());
        assert!(worst < 1e-9, "{name}: {q} off by {worst:e}");
    }
}

#[test]
fn same_unit_same_bits() {
    let mut spec = nineteen_spec(10.0, 30.0, 2.0, 1.0, 2);
    spec.accelerometer = Some(AccelerometerTruth::navigation_grade(1e-4));
    spec.noise_model = crate::model::experiment::tests::colored();
    let exp = SequenceExperiment::new(&spec).unwrap();
    let a = exp.run_unit(&noise(1e-6, 3)).unwrap();
    let b = exp.clone().run_unit(&noise(1e-6, 3)).unwrap();
    assert_eq!(a, b);
    let c = exp.run_unit(&noise(1e-6, 4)).unwrap();
    assert_ne!(a[0].kalman.gyro, c[0].kalman.gyro);
}

#[test]
fn specifications_that_cannot_run_are_refused() {
    let msg = |spec: &ExperimentSpec| SequenceExperiment::new(spec).unwrap_err().to_string();
    assert!(msg(&test_spec(10.0)).contains("static scheme"));
    let mut spec = nineteen_spec(100.0, 9.0, 1.0, 0.105, 1);
    assert!(
        msg(&spec).contains("measurement interval 0.105 s is 10.5 IMU steps"),
        "{}",
        msg(&spec)
    );
    spec.sequence
        .as_mut()
        .unwrap()
        .filter
        .measurement_interval_s = 0.0;
    assert!(msg(&spec).contains("whole number of steps > 0"));
    let mut spec = nineteen_spec(100.0, 9.0, 1.0, 0.1, 1);
    spec.methods = vec![Method::Paper];
    assert!(msg(&spec).contains("Kalman filter and the traditional method only"));
    let mut spec = nineteen_spec(100.0, 9.0, 1.0, 0.1, 1);
    spec.alignment = Alignment::Sensors;
    assert!(msg(&spec).contains("\"reference\""));
    let spec = nineteen_spec(10.0, 9.0, 0.05, 0.1, 1);
    assert!(
        msg(&spec).contains("holds no whole IMU step"),
        "{}",
        msg(&spec)
    );
    let mut spec = nineteen_spec(10.0, 9.0, 1.0, 0.1, 1);
    spec.sequence.as_mut().unwrap().sequence.steps.clear();
    assert!(msg(&spec).contains("no steps"));
}

#[test]
fn the_transition_follows_the_computer_over_an_interval_in_a_turn() {
    // From zero navigation errors, the computer driven over one measurement interval by
    // constant sensor errors (navigation grade) against the filter's transition Phi applied to
    // those sensor states: inside a turn (the Jacobians change within the interval) and in a
    // dwell. The difference is the linearisation (second order in the errors) and the
    // discretisation of Gamma.
    let mut spec = nineteen_spec(20.0, 9.0, 10.0, 1.0, 1);
    spec.site = crate::model::site::test_site(40.0);
    let exp = SequenceExperiment::new(&spec).unwrap();
    let gyro = navigation_grade_gyros();
    let acc = tactical_accelerometers(0.0).errors;
    let mut x = DVector::zeros(filter::STATES);
    let truth = {
        let mut t = AccelerometerTruth::navigation_grade(0.0);
        t.errors = acc;
        spec.truth = gyro;
        spec.accelerometer = Some(t);
        SequenceExperiment::new(&spec).unwrap()
    };
    x.rows_mut(filter::NAV, 24).copy_from(&true_state(&truth));
    for (what, t0) in [("turn", 12.0), ("turn end", 19.5), ("dwell", 3.0)] {
        let k0 = (t0 * spec.rate_hz) as usize;
        let mut nav = NavState::at_rest(Vector3::zeros());
        let mut v_up = 0.0;
        let mut iv = filter::Interval::default();
        let f_n = spec.site.specific_force_nav();
        for m in &exp.motion[k0..k0 + exp.steps_per_measurement()] {
            let dn = m.c_mid * gyro.systematic_error(&m.omega);
            let da = m.c_mid * acc.systematic_error(&m.force);
            let before = filter::up_row_minus_identity(&nav.attitude);
            navigator::step_with_force(&exp.nav, &mut nav, &dn, &da);
            let up = 0.5 * (before + filter::up_row_minus_identity(&nav.attitude));
            v_up += spec.dt() * (da[UP] + up.dot(&(f_n + da)));
            iv.add(&m.c_mid, &m.omega, &m.force, spec.dt());
        }
        let densities = filter::NoiseDensities::new(0.0, spec.dt(), &NoiseModel::white(), [0.0; 3]);
        let mut kf =
            filter::SensorFilter::new(&spec.site, densities, &FilterPriors::default(), spec.dt());
        let predicted = kf.transition(&iv) * &x;
        let eps = nav.attitude.rotation_vector();
        let computed = [nav.v_e, eps.x, nav.v_n, eps.z, eps.y, v_up];
        // Relative to the largest attitude (velocity) error of the interval.
        let scale = |i: usize| {
            let group: &[usize] = if [1, 3, 4].contains(&i) {
                &[1, 3, 4]
            } else {
                &[0, 2, 5]
            };
            group.iter().map(|&j| computed[j].abs()).fold(0.0, f64::max)
        };
        for (i, c) in computed.iter().enumerate() {
            let rel = (predicted[i] - c).abs() / scale(i);
            println!(
                "{what}: state {i}: computer {c:e}, Phi x {:e}, rel {rel:e}",
                predicted[i]
            );
            assert!(rel < 5e-4, "{what}: state {i}: {c:e} vs {:e}", predicted[i]);
        }
    }
}

/// The Monte Carlo of the consistency tests: `seeds` units of a short 19-position sequence
/// (turns at 30 deg/s, 3 s dwells, 10 Hz, a 1 s interval: 111 s, 2 passes) at navigation-grade
/// truth and noise (ARW 0.002 deg/sqrt(h), VRW 0.01 m/s/sqrt(h)), with the gyro noise model
/// `model`, `passes` passes and the filter's `priors`. Returns the mean NEES of the 24 sensor coefficients and the mean squared normalised
/// error of each quantity.
fn monte_carlo(
    seeds: u32,
    model: NoiseModel,
    passes: u32,
    priors: FilterPriors,
) -> (f64, Vec<(Quantity, f64)>) {
    let mut spec = nineteen_spec(10.0, 30.0, 3.0, 1.0, passes);
    spec.site = crate::model::site::test_site(45.0);
    spec.truth = navigation_grade_gyros();
    let vrw = 0.01 / 60.0;
    spec.accelerometer = Some(AccelerometerTruth::navigation_grade(vrw));
    spec.noise_model = model;
    spec.master_seed = 17;
    let arw = deg_to_rad(0.002) / 60.0;
    let sigma = arw / spec.dt().sqrt();
    let exp = SequenceExperiment::new(&spec).unwrap().with_priors(priors);
    let truth = true_state(&exp);
    let values = true_values(&exp);
    let mut nees = 0.0;
    let mut per_quantity = vec![0.0; values.len()];
    for seed in 0..seeds {
        let last = exp.run_unit(&noise(sigma, seed)).unwrap().pop().unwrap();
        let e = estimated_state(&last) - &truth;
        let p = &last.kalman.covariance;
        let chol = p.clone().cholesky().expect("a positive-definite posterior");
        nees += e.dot(&chol.solve(&e));
        for (k, &(q, t)) in values.iter().enumerate() {
            let s = last.kalman.std_of(q).unwrap();
            per_quantity[k] += ((estimate_of(&last, q) - t) / s).powi(2);
        }
    }
    let n = f64::from(seeds);
    (
        nees / n,
        values
            .iter()
            .zip(per_quantity)
            .map(|(&(q, _), s)| (q, s / n))
            .collect(),
    )
}

/// The two-sided `z`-quantile interval of chi-square with `k` degrees of freedom divided by
/// `k / 24`... (Wilson-Hilferty, exact to 1e-3 relative at these k): the interval of a mean of
/// `k / dof` NEES values of `dof` degrees of freedom each.
fn chi_square_mean_interval(dof: f64, samples: f64, z: f64) -> (f64, f64) {
    let k = dof * samples;
    let q = |z: f64| k * (1.0 - 2.0 / (9.0 * k) + z * (2.0 / (9.0 * k)).sqrt()).powi(3);
    (q(-z) / samples, q(z) / samples)
}

/// Priors of navigation grade for the consistency tests: 1e-3 on every `N` entry (1000 ppm,
/// 200 arcsec: 50 to 200 times the truth), the rest as [`FilterPriors::default`].
fn navigation_grade_priors() -> FilterPriors {
    FilterPriors {
        gyro_n: 1e-3,
        accelerometer_n: 1e-3,
        ..FilterPriors::default()
    }
}

fn report(what: &str, seeds: u32, nees: f64, per_quantity: &[(Quantity, f64)]) -> (f64, f64) {
    let (lo, hi) = chi_square_mean_interval(24.0, f64::from(seeds), 2.576);
    let list: Vec<_> = per_quantity
        .iter()
        .map(|(q, m)| format!("{q} {m:.2}"))
        .collect();
    println!(
        "{what}: mean (error / std)^2 per quantity: {}",
        list.join(", ")
    );
    println!("{what}: mean NEES {nees:.3} over {seeds} seeds, 99 % interval [{lo:.3}, {hi:.3}]");
    (lo, hi)
}

#[test]
fn the_filter_std_agrees_with_the_spread_over_seeds() {
    // 200 seeds with white gyro noise and VRW, 2 passes: the mean NEES of the 24 sensor
    // coefficients (gyro b, N, accelerometer b, N, against the filter's posterior covariance
    // of the totals) must lie in the 99 % interval of chi^2(24 x 200) / 200, [22.76, 25.28].
    let seeds = 200;
    let (nees, per_quantity) =
        monte_carlo(seeds, NoiseModel::white(), 2, navigation_grade_priors());
    let (lo, hi) = report("white noise", seeds, nees, &per_quantity);
    assert!(
        (lo..=hi).contains(&nees),
        "NEES {nees} outside [{lo}, {hi}]"
    );
}

#[test]
#[ignore = "a report, not a requirement: with the generous default priors the filter is overconfident (module doc, \"Consistency\")"]
fn with_the_default_priors_the_nees_is_reported() {
    for passes in [1, 2] {
        let seeds = 200;
        let (nees, per_quantity) =
            monte_carlo(seeds, NoiseModel::white(), passes, FilterPriors::default());
        report(
            &format!("default priors, {passes} passes"),
            seeds,
            nees,
            &per_quantity,
        );
    }
}

#[test]
#[ignore = "a report, not a requirement: the filter models a bias instability as a random walk"]
fn under_bias_instability_the_nees_is_reported() {
    // Bias instability of 0.003 deg/h with a 100 s correlation time besides the white noise.
    let model = NoiseModel {
        bias_instability: Some(GaussMarkov {
            sigma_rad_s: [deg_per_h_to_rad_per_s(0.003); 3],
            tau_s: [100.0; 3],
        }),
        ..NoiseModel::white()
    };
    let seeds = 200;
    let (nees, per_quantity) = monte_carlo(seeds, model, 2, navigation_grade_priors());
    report("bias instability", seeds, nees, &per_quantity);
}
