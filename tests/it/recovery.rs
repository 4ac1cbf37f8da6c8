//! Issue 2: noiseless recovery does not depend on the paper's values, and the mechanisms the
//! method rests on (exact vector feedback, the blind spot of the scalar method); issue 16: the
//! same with accelerometer errors, gyros and accelerometers recovered together.

use fogcal::config::{Config, PAPER_TOML, RawAccelerometer, RawConfig, RawMisalignment};
use fogcal::model::alignment::Alignment;
use fogcal::model::calibration::Solver;
use fogcal::model::coefficients::Quantity;
use fogcal::model::experiment::{Experiment, PassOutcome, UnitNoise};
use fogcal::model::names::Named;
use fogcal::model::spec::{Feedback, Method};

fn paper_raw() -> RawConfig {
    toml::from_str(PAPER_TOML).unwrap()
}

fn noiseless(cfg: &Config) -> Vec<PassOutcome> {
    Experiment::new(cfg.spec(0))
        .unwrap()
        .run_unit(&UnitNoise {
            sigma_index: 0,
            sigma_rad_s: 0.0,
            seed: 0,
        })
        .unwrap()
}

/// Largest relative error of the last pass over `quantities` (absolute error over the group's
/// largest truth where the truth is 0).
fn worst_relative(cfg: &Config, passes: &[PassOutcome], method: Method, solver: Solver) -> f64 {
    let last = passes.last().unwrap();
    let est = last.method(method).estimate(solver).unwrap();
    solver
        .quantities()
        .iter()
        .map(|&q| {
            let t = cfg.spec(0).truth.value(q);
            let e = est.value(q).unwrap();
            let scale = if t != 0.0 {
                t.abs()
            } else {
                Quantity::GYRO
                    .iter()
                    .filter(|g| g.unit() == q.unit())
                    .map(|&g| cfg.spec(0).truth.value(g).abs())
                    .fold(0.0, f64::max)
            };
            (e - t).abs() / scale
        })
        .fold(0.0, f64::max)
}

/// The paper's bound, 4.8e-10 %, as a fraction.
const BOUND: f64 = 4.8e-12;

fn coefficient_sets() -> Vec<(f64, [f64; 3], [f64; 3], RawMisalignment)> {
    vec![
        (
            20.0,
            [1e-3, -2e-3, 5e-4],
            [0.5, -0.2, 0.1],
            RawMisalignment {
                xy: 0.01,
                yx: -0.02,
                zx: 0.005,
                xz: 0.03,
                yz: -0.01,
                zy: 0.02,
            },
        ),
        (
            43.0,
            [-0.015, 0.03, 0.008],
            [-0.02, 0.04, -0.01],
            RawMisalignment {
                xy: -0.05,
                yx: 0.0,
                zx: 0.02,
                xz: -0.01,
                yz: 0.03,
                zy: 0.04,
            },
        ),
        (
            70.0,
            [0.004, 0.004, -0.006],
            [0.003, 0.002, 0.05],
            RawMisalignment {
                xy: 0.002,
                yx: 0.01,
                zx: -0.03,
                xz: 0.0,
                yz: 0.015,
                zy: -0.005,
            },
        ),
        (
            -35.0,
            [0.05, -0.04, 0.02],
            [-0.1, 0.07, 0.0124],
            RawMisalignment {
                xy: 0.08,
                yx: -0.06,
                zx: 0.01,
                xz: -0.04,
                yz: 0.02,
                zy: 0.03,
            },
        ),
    ]
}

#[test]
fn issue_2_noiseless_recovery_on_other_coefficients_and_latitudes() {
    for (lat, dk, bias, mis) in coefficient_sets() {
        let mut raw = paper_raw();
        raw.site.latitude_deg = lat;
        raw.truth.scale_factor = dk;
        raw.truth.bias_deg_per_h = bias;
        raw.truth.misalignment_deg = mis;
        let cfg = Config::validate(raw).unwrap();
        let passes = noiseless(&cfg);
        for solver in [Solver::ClosedForm, Solver::LeastSquares] {
            for method in [Method::Paper, Method::Traditional] {
                let w = worst_relative(&cfg, &passes, method, solver);
                assert!(w <= BOUND, "lat {lat}, {} {solver}: {w:e}", method.name());
            }
        }
        // All twelve coefficients individually, from the vector solver.
        let w = worst_relative(&cfg, &passes, Method::Paper, Solver::Vector);
        assert!(w <= 1e-10, "lat {lat} vector: {w:e}");
    }
}

#[test]
fn issue_2_paper_errors_fall_pass_by_pass_to_round_off() {
    let cfg = Config::paper();
    let passes = noiseless(&cfg);
    let per_pass: Vec<f64> = (0..passes.len())
        .map(|p| worst_relative(&cfg, &passes[..=p], Method::Paper, Solver::ClosedForm))
        .collect();
    // First pass: second-order errors of the 2.3 % scale factors; then quadratic convergence.
    assert!(per_pass[0] > 1e-4 && per_pass[0] < 1e-2, "{per_pass:?}");
    assert!(per_pass[1] < 1e-6, "{per_pass:?}");
    assert!(per_pass[2] < BOUND && per_pass[3] < BOUND, "{per_pass:?}");
}

#[test]
fn issue_2_scalar_feedback_stalls_where_vector_feedback_converges() {
    // The scalar method cannot see the antisymmetric part of N_d: fed back alone, it stalls.
    let mut raw = paper_raw();
    raw.identification.feedback = Feedback::Scalar;
    let cfg = Config::validate(raw.clone()).unwrap();
    let stalled = worst_relative(&cfg, &noiseless(&cfg), Method::Paper, Solver::ClosedForm);
    assert!(stalled > 1e-7, "scalar feedback reached {stalled:e}");
    // With a symmetric N_d there is nothing it cannot see, and it converges as well.
    raw.truth.misalignment_deg = RawMisalignment {
        xy: 0.01,
        yx: -0.01,
        zx: -0.02,
        xz: 0.02,
        yz: 0.03,
        zy: -0.03,
    };
    let cfg = Config::validate(raw).unwrap();
    assert!(cfg.spec(0).truth.n_matrix() == cfg.spec(0).truth.n_matrix().transpose());
    let converged = worst_relative(&cfg, &noiseless(&cfg), Method::Paper, Solver::ClosedForm);
    assert!(
        converged <= BOUND,
        "symmetric N with scalar feedback: {converged:e}"
    );
}

#[test]
fn issue_2_sensor_alignment_and_full_model_also_recover() {
    for (alignment, yaw_reset) in [("sensors", true), ("reference", false), ("sensors", false)] {
        let mut raw = paper_raw();
        raw.run.alignment = Alignment::from_name(alignment).unwrap();
        raw.run.yaw_reset = yaw_reset;
        let cfg = Config::validate(raw).unwrap();
        let w = worst_relative(&cfg, &noiseless(&cfg), Method::Paper, Solver::ClosedForm);
        assert!(w <= BOUND, "{alignment}, yaw_reset {yaw_reset}: {w:e}");
    }
}

#[test]
fn issue_2_first_pass_error_is_second_order_in_the_coefficients() {
    // Halving all twelve coefficients quarters the first-pass error of the paper method: the first pass
    // is exact to first order, its error is the nonlinearity that feedback removes.
    let first = |scale: f64| {
        let mut raw = paper_raw();
        let t = &mut raw.truth;
        t.scale_factor = t.scale_factor.map(|x| x * scale);
        t.bias_deg_per_h = t.bias_deg_per_h.map(|x| x * scale);
        let m = &mut t.misalignment_deg;
        for v in [
            &mut m.xy, &mut m.yx, &mut m.zx, &mut m.xz, &mut m.yz, &mut m.zy,
        ] {
            *v *= scale;
        }
        let cfg = Config::validate(raw).unwrap();
        let passes = noiseless(&cfg);
        let est = passes[0]
            .method(Method::Paper)
            .estimate(Solver::ClosedForm)
            .unwrap();
        (est.value(Quantity::DkX).unwrap() - cfg.spec(0).truth.value(Quantity::DkX)).abs()
    };
    let ratio = first(1.0) / first(0.5);
    assert!((3.0..5.0).contains(&ratio), "ratio {ratio}");
}

#[test]
fn issue_16_gyros_and_accelerometers_recover_together_on_other_truths_latitudes_and_alignments() {
    // Two other gyro truths and latitudes (20 and -35 deg), each with an accelerometer truth of
    // its own (one with a zero angle), both alignments: `verify`'s check of the last pass, at
    // the paper's bound, on all nine gyro quantities and all twelve accelerometer coefficients
    // of both methods, estimated together in one noiseless run.
    let accelerometers = [
        "bias_ug = [-120.0, 15.0, 40.0]\nscale_factor_ppm = [-60.0, 25.0, 10.0]\nmisalignment_arcsec = { xy = -4.0, yx = 7.0, zx = 0.0, xz = 3.0, yz = -9.0, zy = 2.0 }",
        "bias_ug = [300.0, -80.0, 5.0]\nscale_factor_ppm = [150.0, -40.0, 90.0]\nmisalignment_arcsec = { xy = 30.0, yx = -25.0, zx = 12.0, xz = -18.0, yz = 6.0, zy = 40.0 }",
    ];
    let sets = coefficient_sets();
    for (i, (lat, dk, bias, mis)) in [sets[0].clone(), sets[3].clone()].into_iter().enumerate() {
        for alignment in [Alignment::Reference, Alignment::Sensors] {
            let mut raw = paper_raw();
            raw.site.latitude_deg = lat;
            raw.truth.scale_factor = dk;
            raw.truth.bias_deg_per_h = bias;
            raw.truth.misalignment_deg = mis.clone();
            raw.run.alignment = alignment;
            let acc: RawAccelerometer = toml::from_str(accelerometers[i]).unwrap();
            raw.truth.accelerometer = Some(acc);
            let cfg = Config::validate(raw).unwrap();
            let report = fogcal::analysis::verify::verify(&cfg, 0).unwrap();
            let what = format!("lat {lat}, {}", alignment.spelling());
            assert_eq!(report.accelerometer.truth, "configuration", "{what}");
            assert_eq!(report.accelerometer.methods.len(), 2, "{what}");
            let failures = report.failures(4.8e-10);
            assert!(failures.is_empty(), "{what}: {failures:?}");
            // The check can fail: the paper method's first pass is off at second order.
            let first = &report.accelerometer.methods[0].passes[0];
            let worst = first
                .quantities
                .iter()
                .filter_map(|q| q.rel_error_pct)
                .fold(0.0f64, |a, b| a.max(b.abs()));
            assert!(worst > 1e-6, "{what}: pass 0 {worst:e} %");
        }
    }
}
