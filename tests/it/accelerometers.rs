//! Issue 16: accelerometers with errors, end to end. A sweep with `[truth.accelerometer]` runs,
//! writes the same tables at every lane width, and moves only the paper method's gyro estimates
//! (the traditional method never sees the accelerometers, and the gyro draws have streams of
//! their own); its estimates and summary have the twelve `acc_*` quantities of both methods under
//! every solver, which `summary`, `plot`, `report` and `compare` show; bad accelerometer keys and
//! orientation sets that cannot identify the accelerometers are refused with the key and the
//! reason.

use std::path::Path;

use crate::support::{
    Tables, assert_same_tables, fogcal_fails, fogcal_ok, p, run_sweep, smoke_with, tables, tempdir,
    text,
};
use fogcal::model::coefficients::Quantity;
use fogcal::model::spec::Method;

const ACCELEROMETERS: &str = "[truth.accelerometer]
bias_ug = [50.0, -30.0, 20.0]
scale_factor_ppm = [30.0, -20.0, 50.0]
misalignment_arcsec = { xy = 10.0, yx = -8.0, zx = 6.0, xz = -10.0, yz = 12.0, zy = -5.0 }
vrw_m_s_sqrt_h = 0.02

[imu]";

/// One `(from, to)` edit of a sweep file.
type Edit<'a> = (&'a str, &'a str);

/// The smoke sweep with navigation-grade accelerometer errors (`extra` replaces the VRW line).
fn with_accelerometers(dir: &Path, file: &str, extra: &[(&str, &str)]) -> std::path::PathBuf {
    let mut edits = vec![("[imu]", ACCELEROMETERS)];
    edits.extend_from_slice(extra);
    smoke_with(dir, file, &edits)
}

#[test]
fn issue_16_every_width_writes_the_same_tables_with_accelerometer_errors() {
    let dir = tempdir();
    let sweep = with_accelerometers(dir.path(), "acc.toml", &[]);
    let reference_dir = dir.path().join("lanes-2");
    run_sweep(&sweep, &reference_dir, &["--lanes", "2"]);
    let reference = tables(&reference_dir);
    for lanes in ["4", "8", "16"] {
        let out = dir.path().join(format!("lanes-{lanes}"));
        run_sweep(&sweep, &out, &["--lanes", lanes]);
        assert_same_tables(&reference, &tables(&out), &format!("--lanes {lanes} vs 2"));
    }
    // Against ideal accelerometers: the traditional estimates are the same bits, the paper's
    // move (but little: second-order coupling, docs/studies/accelerometers.md).
    let ideal_dir = dir.path().join("ideal");
    run_sweep(&smoke_with(dir.path(), "ideal.toml", &[]), &ideal_dir, &[]);
    let ideal = tables(&ideal_dir);
    // Without [truth.accelerometer] no accelerometer row (the nightly baseline's exact compare,
    // compare::issue4_nightly_recipe..., checks that those tables are the same bits as before).
    assert!(
        !ideal
            .estimates
            .iter()
            .any(|r| r.quantity.is_accelerometer())
    );
    assert!(!ideal.summary.iter().any(|r| r.quantity.is_accelerometer()));
    let gyro: Vec<_> = reference
        .estimates
        .iter()
        .filter(|r| !r.quantity.is_accelerometer())
        .collect();
    assert_eq!(ideal.estimates.len(), gyro.len());
    let mut moved = 0;
    for (a, b) in ideal.estimates.iter().zip(gyro) {
        assert_eq!(
            (
                a.sigma_index,
                a.seed,
                a.pass,
                a.method,
                a.solver,
                a.quantity
            ),
            (
                b.sigma_index,
                b.seed,
                b.pass,
                b.method,
                b.solver,
                b.quantity
            )
        );
        match a.method {
            Method::Traditional => assert_eq!(a.estimate.to_bits(), b.estimate.to_bits()),
            Method::Paper => {
                if a.estimate != b.estimate {
                    moved += 1;
                }
            }
            Method::Kalman => panic!("a static sweep has no Kalman rows"),
        }
    }
    assert!(
        moved > 0,
        "the paper's gyro estimates see the accelerometers"
    );
    accelerometer_rows_are_complete(&reference);
    accelerometer_rows_reach_the_tools(&reference_dir, &dir.path().join("lanes-4"));
}

/// The twelve accelerometer quantities of both methods under every solver of every (grid point,
/// seed, pass), after the solver's gyro quantities, with their documented truths and units, the
/// same values under every solver (one least squares), and in the summary.
fn accelerometer_rows_are_complete(t: &Tables) {
    use std::collections::BTreeMap;
    let mut blocks: BTreeMap<(u32, u32, u32, String, String), Vec<Quantity>> = BTreeMap::new();
    let mut values: BTreeMap<(u32, u32, u32, String, Quantity), Vec<u64>> = BTreeMap::new();
    for r in &t.estimates {
        let key = (r.sigma_index, r.seed, r.pass, r.method.name().to_string());
        blocks
            .entry((
                key.0,
                key.1,
                key.2,
                key.3.clone(),
                r.solver.name().to_string(),
            ))
            .or_default()
            .push(r.quantity);
        if r.quantity.is_accelerometer() {
            values
                .entry((key.0, key.1, key.2, key.3, r.quantity))
                .or_default()
                .push(r.estimate.to_bits());
            let want = match r.quantity.name() {
                "acc_b_x" => Some((50.0, "micro-g")),
                "acc_k_z" => Some((50.0, "ppm")),
                "acc_v_yz" => Some((12.0, "arcsec")),
                _ => None,
            };
            if let Some((truth, unit)) = want {
                assert!((r.truth - truth).abs() < 1e-9 * truth, "{r:?}");
                assert_eq!(r.quantity.unit().symbol(), unit);
            }
            // With a VRW of 0.02 m/s/sqrt(h) the estimates are off, but by little.
            let rel = r.rel_error.expect("no zero truth here");
            assert!(rel != 0.0 && rel.abs() < 0.5, "{r:?}");
        }
    }
    let solvers: std::collections::BTreeSet<&str> = blocks.keys().map(|k| k.4.as_str()).collect();
    assert!(solvers.len() >= 2, "{solvers:?}");
    for (key, qs) in &blocks {
        let n = qs.len();
        assert!(n == 9 + 12 || n == 15 + 12, "{key:?}: {n} quantities");
        assert_eq!(qs[n - 12..], Quantity::ACCELEROMETER, "{key:?}");
    }
    for (key, v) in &values {
        assert_eq!(v.len(), solvers.len(), "{key:?}");
        assert!(
            v.iter().all(|x| *x == v[0]),
            "{key:?}: differs between solvers"
        );
    }
    let summary: Vec<_> = t
        .summary
        .iter()
        .filter(|r| r.quantity.is_accelerometer())
        .collect();
    assert_eq!(summary.len() % 12, 0);
    assert!(!summary.is_empty());
    for r in summary {
        assert!(
            r.rel_error_rms.is_some() && r.abs_error_rms.is_some(),
            "{r:?}"
        );
    }
}

/// `summary`, `plot`, `report` and `compare` of a run with accelerometer rows.
fn accelerometer_rows_reach_the_tools(run: &std::path::Path, other: &std::path::Path) {
    let out = text(&fogcal_ok(["summary", p(run)]).stdout);
    for head in ["acc_b_x, %", "acc_k_y, %", "acc_v_zy, %"] {
        assert!(out.contains(head), "{head} not in\n{out}");
    }
    let figures = run.join("figures");
    let listed = text(&fogcal_ok(["plot", p(run), "--out", p(&figures)]).stdout);
    for stem in [
        "fig6a_accelerometer_biases",
        "fig6b_accelerometer_scale_factors",
        "fig6c_accelerometer_misalignments",
    ] {
        let file = figures.join(format!("{stem}.svg"));
        assert!(listed.contains(stem), "{listed}");
        let svg = std::fs::read_to_string(&file).unwrap();
        assert!(svg.contains("acc_"), "{stem} has no accelerometer legend");
    }
    let report = run.join("report.md");
    fogcal_ok([
        "report",
        p(run),
        "--format",
        "markdown",
        "--out",
        p(&report),
    ]);
    let md = std::fs::read_to_string(&report).unwrap();
    for needle in [
        "acc_b_x",
        "micro-g",
        "acc_v_xy",
        "arcsec",
        "fig6a_accelerometer_biases",
    ] {
        assert!(md.contains(needle), "{needle} not in the report");
    }
    // The same tables at another lane width: an exact comparison over every cell, the
    // accelerometer cells included.
    let cmp = text(&fogcal_ok(["compare", p(run), p(other)]).stdout);
    assert!(cmp.contains("differences: 0"), "{cmp}");
    let estimates = tables(run).estimates.len();
    assert!(
        cmp.contains(&format!("{estimates} estimates")),
        "every row compared, the accelerometers' too: {cmp}"
    );
}

#[test]
fn issue_16_bad_accelerometer_keys_and_sets_are_refused_with_the_key() {
    let dir = tempdir();
    let cases: [(&[Edit], &[&str]); 4] = [
        (
            &[("bias_ug = [50.0,", "bias_ug = [5e6,")],
            &["truth.accelerometer.bias_ug[0]", "micro-g"],
        ),
        (
            &[("vrw_m_s_sqrt_h = 0.02", "vrw_m_s_sqrt_h = -1.0")],
            &["truth.accelerometer.vrw_m_s_sqrt_h", "negative"],
        ),
        (
            &[(
                "vrw_m_s_sqrt_h = 0.02",
                "vrw_m_s_sqrt_h = 0.02\nvrw_ug_sqrt_hz = 20.0",
            )],
            &["vrw_ug_sqrt_hz", "only one"],
        ),
        (
            &[("vrw_m_s_sqrt_h", "vrw_m_s_sqrt")],
            &["vrw_m_s_sqrt", "did you mean"],
        ),
    ];
    for (i, (edits, wanted)) in cases.iter().enumerate() {
        let sweep = with_accelerometers(dir.path(), &format!("bad{i}.toml"), edits);
        let (_, err) = fogcal_fails(["run", p(&sweep), "--out", p(&dir.path().join("x"))]);
        for w in *wanted {
            assert!(err.contains(w), "case {i}: {w:?} not in {err}");
        }
    }
    // Twelve orientations that turn the body about Up (4 headings) at three tilts about its
    // north axis: the gyros see the Earth rate in every direction, but the body x axis is never
    // tilted against gravity, so x's scale factor cannot be separated from its bias.
    let mut list = String::from("[table]\norientations = [\n");
    for tilt in [0.0, 45.0, 90.0] {
        for heading in [0.0, 90.0, 180.0, 270.0] {
            list.push_str(&format!(
                "  {{ rotations = [{{ axis = \"up\", angle_deg = {heading:?} }}, {{ axis = \"north\", angle_deg = {tilt:?} }}] }},\n"
            ));
        }
    }
    list.push_str("]\n\n[imu]");
    let four = list.as_str();
    let sweep = with_accelerometers(
        dir.path(),
        "four.toml",
        &[
            ("[imu]", four),
            ("solver = \"closed-form\"", "solver = \"vector\""),
        ],
    );
    let (_, err) = fogcal_fails(["run", p(&sweep), "--out", p(&dir.path().join("y"))]);
    assert!(err.contains("table.orientations"), "{err}");
    assert!(err.contains("accelerometer coefficients"), "{err}");
    assert!(err.contains("acc_k_x"), "{err}");
}

#[test]
fn issue_16_without_the_key_the_resolved_configuration_is_unchanged() {
    // The manifest records the resolved configuration and hashes it into the run's identity:
    // a sweep without [truth.accelerometer] must serialise as before (no new key), and one with
    // it must keep every value.
    let smoke =
        std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/sweeps/smoke.toml")).unwrap();
    let raw = fogcal::config::RawConfig::from_toml(&smoke, "smoke").unwrap();
    assert!(raw.truth.accelerometer.is_none());
    let text = toml::to_string(&raw).unwrap();
    assert!(!text.contains("accelerometer"), "{text}");
    let with = smoke.replacen("[imu]", ACCELEROMETERS, 1);
    let raw = fogcal::config::RawConfig::from_toml(&with, "acc").unwrap();
    let acc = raw.truth.accelerometer.clone().unwrap();
    assert_eq!(acc.bias_ug, [50.0, -30.0, 20.0]);
    let again = fogcal::config::RawConfig::from_toml(&toml::to_string(&raw).unwrap(), "again");
    assert_eq!(again.unwrap(), raw);
    let config = fogcal::config::Config::from_toml(&with, "acc").unwrap();
    let truth = config.spec(0).accelerometer.unwrap();
    // 50 micro-g with g0 = 9.80665; 30 ppm; 10 arcsec; 0.02 m/s/sqrt(h) = 0.02/60 m/s/sqrt(s).
    assert!((truth.errors.bias_m_s2[0] - 50e-6 * 9.80665).abs() < 1e-18);
    assert!((truth.errors.scale_factor[0] - 30e-6).abs() < 1e-18);
    assert!((truth.errors.misalignment_rad.xy - 10.0_f64.to_radians() / 3600.0).abs() < 1e-18);
    assert!((truth.vrw_m_s_sqrt_s[2] - 0.02 / 60.0).abs() < 1e-18);
}
