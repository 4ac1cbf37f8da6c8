//! Issue 17: the static scheme and a table sequence in one sweep (an axis over `table.scheme`).
//! The filter's rows carry their own std, the traditional method's dwell positions are its
//! `runs` rows, and the tables are the same whatever the threads, a resume after SIGKILL or a
//! 3-shard merge; every tool reads them.

use std::path::{Path, PathBuf};

use fogcal::model::calibration::Solver;
use fogcal::model::coefficients::Quantity;
use fogcal::model::spec::Method;

use crate::support::{
    assert_same_tables, fogcal_ok, fogcal_output, kill_after_two_checkpointed_units, p, smoke_with,
    table_bytes, tables, tempdir, text,
};

/// The smoke sweep at one noise level (and with accelerometer errors and their noise), 3 seeds,
/// one feedback pass, at 20 Hz: 12 static runs of 30 s against a 19-position sequence of
/// 2-s dwells and quarter turns at 30 deg/s (3 s each), swept by the axis `scheme`.
pub fn schemes_sweep(dir: &Path) -> PathBuf {
    let path = smoke_with(
        dir,
        "schemes.toml",
        &[
            (
                "sigma_rad_s = { from = 1e-8, to = 1e-6, points = 3 }",
                "sigma_rad_s = [1e-6]",
            ),
            ("seeds = 4", "seeds = 3"),
            ("rate_hz = 50.0", "rate_hz = 20.0"),
            ("autonomous_s = 120.0", "autonomous_s = 30.0"),
            ("iterations = 2", "iterations = 1"),
            (
                "methods = [\"paper\", \"traditional\"]",
                "methods = [\"paper\", \"traditional\", \"kalman\"]",
            ),
        ],
    );
    let extra = "\n[truth.accelerometer]\nbias_ug = [50.0, -30.0, 20.0]\nscale_factor_ppm = [30.0, -20.0, 50.0]\n\
        misalignment_arcsec = { xy = 10.0, yx = -8.0, zx = 6.0, xz = -10.0, yz = 12.0, zy = -5.0 }\n\
        vrw_m_s_sqrt_h = 0.01\n\
        [table]\nscheme = \"static\"\nsequence = \"nineteen-position\"\nturn_rate_deg_s = 30.0\ndwell_s = 2.0\n\
        [kalman]\nmeasurement_interval_s = 0.1\n\
        [[axis]]\nname = \"scheme\"\nkeys = [\"table.scheme\"]\nvalues = [\"static\", \"sequence\"]\n";
    // `[truth.accelerometer]` must follow `[truth]`'s keys: insert it before `[imu]`.
    let body = std::fs::read_to_string(&path).unwrap();
    let (acc, rest) = extra.split_at(extra.find("[table]").unwrap());
    let body = body.replacen("[imu]", &format!("{acc}\n[imu]"), 1) + rest;
    std::fs::write(&path, body).unwrap();
    path
}

#[test]
fn issue_17_the_filter_and_the_dwells_fill_the_tables_of_a_sequence() {
    let dir = tempdir();
    let cfg = schemes_sweep(dir.path());
    let out = dir.path().join("run");
    fogcal_ok(["run", p(&cfg), "--out", p(&out), "--quiet"]);
    let t = tables(&out);
    // Grid point 0 is static, 1 the sequence.
    let at = |point: u32, m: Method| {
        t.estimates
            .iter()
            .filter(move |r| r.sigma_index == point && r.method == m)
    };
    assert_eq!(at(0, Method::Kalman).count(), 0);
    assert_eq!(at(1, Method::Paper).count(), 0);
    // The filter: every gyro and accelerometer quantity per seed and pass, with its own std.
    let kalman: Vec<_> = at(1, Method::Kalman).collect();
    assert_eq!(kalman.len(), 3 * 2 * (15 + 12));
    for r in &kalman {
        assert_eq!(r.solver, Solver::Filter);
        let s = r.filter_std.expect("the filter's std");
        assert!(s > 0.0 && s.is_finite(), "{r:?}");
    }
    assert!(
        t.estimates
            .iter()
            .filter(|r| r.method != Method::Kalman)
            .all(|r| r.filter_std.is_none())
    );
    for q in Quantity::GYRO.iter().chain(&Quantity::ACCELEROMETER) {
        assert!(kalman.iter().any(|r| r.quantity == *q), "{q:?}");
    }
    // The traditional method on the dwells: the drift solvers the 19 positions allow (the
    // vector one; no closed forms off the standard set, and the scalar products of six up
    // vectors do not determine the nine coefficients), and a runs row per dwell position.
    let solvers: std::collections::BTreeSet<Solver> =
        at(1, Method::Traditional).map(|r| r.solver).collect();
    let spec = fogcal::config::Config::from_file(&cfg)
        .unwrap()
        .spec(1)
        .clone();
    let positions = spec.sequence.as_ref().unwrap().positions();
    let allowed: std::collections::BTreeSet<Solver> = Solver::FROM_DRIFTS
        .into_iter()
        .filter(|&s| fogcal::model::calibration::check_solver(s, &spec.site, &positions).is_ok())
        .collect();
    assert!(allowed.contains(&Solver::Vector) && !allowed.contains(&Solver::ClosedForm));
    assert_eq!(solvers, allowed);
    let dwell_runs = t
        .runs
        .iter()
        .filter(|r| r.sigma_index == 1 && r.seed == 0 && r.pass == 0)
        .count();
    assert_eq!(dwell_runs, 19);
    assert!(
        t.runs
            .iter()
            .all(|r| r.sigma_index == 0 || r.method == Method::Traditional)
    );
    assert!(
        t.summary
            .iter()
            .any(|r| r.method == Method::Kalman && r.solver == Solver::Filter)
    );
    // Every tool reads the three methods.
    let summary = fogcal_ok(["summary", p(&out)]);
    assert!(
        text(&summary.stdout).contains("kalman"),
        "{}",
        text(&summary.stdout)
    );
    let figures = dir.path().join("figures");
    fogcal_ok(["plot", p(&out), "--out", p(&figures)]);
    assert!(std::fs::read_dir(&figures).unwrap().count() > 0);
    fogcal_ok(["report", p(&out)]);
    let compared = fogcal_ok(["compare", p(&out), p(&out)]);
    assert!(
        text(&compared.stdout).contains("differences: 0"),
        "{}",
        text(&compared.stdout)
    );
}

#[test]
fn issue_17_a_sweep_over_the_scheme_is_the_same_whatever_threads_resume_and_shards() {
    let dir = tempdir();
    let cfg = schemes_sweep(dir.path());
    let run = |out: &Path, args: &[&str]| {
        let mut all = vec!["run", p(&cfg), "--out", p(out), "--quiet"];
        all.extend_from_slice(args);
        fogcal_ok(all)
    };
    let one = dir.path().join("t1");
    run(&one, &["--threads", "1"]);
    let reference = table_bytes(&one);
    let two = dir.path().join("t2");
    run(&two, &["--threads", "2"]);
    assert_eq!(table_bytes(&two), reference, "two threads");
    let t = tables(&one);

    // SIGKILL once some units are checkpointed (one per batch), then --resume.
    let killed = dir.path().join("killed");
    kill_after_two_checkpointed_units(&cfg, &killed, 1);
    run(&killed, &["--resume", "--threads", "2"]);
    assert_same_tables(&tables(&killed), &t, "a resume after SIGKILL");
    assert_eq!(table_bytes(&killed), reference, "a resume after SIGKILL");

    let sharded = dir.path().join("sharded");
    for i in 0..3 {
        run(&sharded, &["--shard", &format!("{i}/3")]);
    }
    fogcal_ok(["merge", p(&sharded)]);
    assert_same_tables(&tables(&sharded), &t, "3 shards, merged");
}

/// Issue 17: `fogcal verify --point K` runs the noiseless chain of a sequence point: with
/// feedback the filter recovers every gyro and accelerometer coefficient; a point the sweep
/// does not have is refused by name.
///
/// Tolerance 1e-7 % (1e-9 relative). The worst error per pass falls as 8e2, 15, 5e-4, 2e-7,
/// 1e-9 % (the linearisation error shrinks quadratically with the residual) and then stays at
/// 1.4e-9 % (gyros) and 3.5e-9 % (accelerometers): round-off in the computed velocities,
/// amplified by the weakest direction of this short sequence (92 s; a common rotation of both
/// triads about body x, which only the Earth rate reveals), in its quantities (`w_ny`,
/// `acc_v_yz`, `acc_v_zy`). It is the same at 100 Hz, 3 to 4 times smaller with turns at
/// 9 deg/s (218 s), and 1.6e-11 % on the 750-s sequence of `sweeps/schemes.toml`.
#[test]
fn issue_17_verify_reports_the_filters_noiseless_recovery() {
    let dir = tempdir();
    let cfg = schemes_sweep(dir.path());
    let body = std::fs::read_to_string(&cfg)
        .unwrap()
        .replace("iterations = 1", "iterations = 4");
    std::fs::write(&cfg, body).unwrap();
    let args = ["verify", p(&cfg), "--point", "1", "--tolerance-pct", "1e-7"];
    let out = fogcal_ok(args.iter().copied().chain(["--json"]));
    let report: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(report["point"], 1);
    for part in [&report, &report["accelerometer"]] {
        let worst = part["max_abs_rel_error_pct"]["kalman"].as_f64().unwrap();
        assert!(worst < 1e-7, "{worst:e} %");
    }
    let passes = report["methods"]
        .as_array()
        .unwrap()
        .iter()
        .find(|m| m["method"] == "kalman")
        .unwrap()["passes"]
        .as_array()
        .unwrap()
        .len();
    assert_eq!(passes, 5);
    let text_out = fogcal_ok(args);
    assert!(text(&text_out.stdout).contains("axis_scheme = \"sequence\""));
    let missing = fogcal_output(["verify", p(&cfg), "--point", "2"]);
    assert_eq!(missing.status.code(), Some(2));
    assert!(text(&missing.stderr).contains("has 2 grid points, 0 to 1"));
}
