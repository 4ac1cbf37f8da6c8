//! Issue 2: `fogcal verify` as a user runs it.

use crate::support::{fogcal, tempdir, write};

/// The paper's configuration, edited by `edit`, written to `dir/name`.
fn write_config(
    dir: &tempfile::TempDir,
    name: &str,
    edit: impl Fn(String) -> String,
) -> std::path::PathBuf {
    write(
        dir.path(),
        name,
        &edit(fogcal::config::PAPER_TOML.to_string()),
    )
}

#[test]
fn issue_2_verify_meets_the_paper_bound_and_prints_every_pass() {
    let out = fogcal().arg("verify").output().unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let text = String::from_utf8(out.stdout).unwrap();
    for pass in 0..4 {
        assert!(
            text.contains(&format!("method paper, pass {pass}")),
            "{text}"
        );
        assert!(text.contains(&format!("method traditional, pass {pass}")));
    }
    assert!(text.contains("max |relative error| of the last pass"));
}

#[test]
fn issue_2_verify_json_has_the_documented_shape() {
    let out = fogcal().args(["verify", "--json"]).output().unwrap();
    assert!(out.status.success());
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(v["config"], "paper");
    let methods = v["methods"].as_array().unwrap();
    assert_eq!(methods.len(), 2);
    assert_eq!(methods[0]["method"], "paper");
    let passes = methods[0]["passes"].as_array().unwrap();
    assert_eq!(passes.len(), 4);
    assert_eq!(passes[0]["pass"], 0);
    let qs = passes[3]["quantities"].as_array().unwrap();
    let names: Vec<_> = qs.iter().map(|q| q["name"].as_str().unwrap()).collect();
    assert_eq!(
        names,
        [
            "dk_x", "dk_y", "dk_z", "w_nx", "w_ny", "w_nz", "D_xy", "D_yz", "D_xz"
        ]
    );
    let d_yz = &qs[7];
    assert_eq!(d_yz["truth"], 0.0);
    assert!(d_yz["rel_error_pct"].is_null());
    assert!(d_yz["abs_error"].as_f64().unwrap().abs() < 1e-12);
    for q in qs {
        for key in ["truth", "estimate", "abs_error"] {
            assert!(q[key].is_number(), "{q}");
        }
    }
    for m in ["paper", "traditional"] {
        let max = v["max_abs_rel_error_pct"][m].as_f64().unwrap();
        assert!(max <= 4.8e-10 && max > 0.0, "{m}: {max}");
    }
}

#[test]
fn issue_2_verify_fails_a_tolerance_it_misses() {
    let out = fogcal()
        .args(["verify", "--tolerance-pct", "1e-16"])
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&out.stderr).contains("exceed"));
}

#[test]
fn issue_2_singular_latitude_is_a_clear_error_and_least_squares_survives_the_equator() {
    let dir = tempdir();
    let at45 = write_config(&dir, "lat45.toml", |t| {
        t.replace("latitude_deg = 58.0", "latitude_deg = 45.0")
    });
    let out = fogcal().arg("verify").arg(&at45).output().unwrap();
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("identification.solver") && err.contains("45") && err.contains("vector"),
        "{err}"
    );
    assert!(!String::from_utf8_lossy(&out.stdout).contains("NaN"));
    // The vector solver works at 45 deg.
    let out = fogcal()
        .arg("verify")
        .arg(&at45)
        .args(["--solver", "vector"])
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );

    let at0 = write_config(&dir, "lat0.toml", |t| {
        t.replace("latitude_deg = 58.0", "latitude_deg = 0.0")
    });
    let out = fogcal().arg("verify").arg(&at0).output().unwrap();
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("least-squares"));
    let out = fogcal()
        .arg("verify")
        .arg(&at0)
        .args(["--solver", "least-squares", "--json"])
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(!String::from_utf8_lossy(&out.stdout).contains("NaN"));
}

#[test]
fn issue_2_unknown_key_names_the_file_and_key() {
    let dir = tempdir();
    let bad = write_config(&dir, "typo.toml", |t| t.replace("rate_hz", "rate_hertz"));
    let out = fogcal().arg("verify").arg(&bad).output().unwrap();
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("typo.toml") && err.contains("rate_hertz"),
        "{err}"
    );
}

#[test]
fn issue_16_verify_recovers_the_accelerometers_of_the_built_in_and_a_configured_truth() {
    // Without [truth.accelerometer] (the embedded paper configuration): the built-in
    // navigation-grade triad, all twelve within the paper's bound in the last pass, both methods;
    // the paper method's first pass is visibly off (second order), so the check can fail.
    let out = fogcal().args(["verify", "--json"]).output().unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let acc = &v["accelerometer"];
    assert_eq!(acc["truth"], "built-in navigation grade");
    let names: Vec<&str> = fogcal::model::coefficients::Quantity::ACCELEROMETER
        .iter()
        .map(|q| q.name())
        .collect();
    let methods = acc["methods"].as_array().unwrap();
    assert_eq!(methods.len(), 2);
    for m in methods {
        let passes = m["passes"].as_array().unwrap();
        assert_eq!(passes.len(), 4);
        let last = passes[3]["quantities"].as_array().unwrap();
        let got: Vec<&str> = last.iter().map(|q| q["name"].as_str().unwrap()).collect();
        assert_eq!(got, names);
        for q in last {
            let rel = q["rel_error_pct"].as_f64().unwrap();
            assert!(rel.abs() <= 4.8e-10, "{q}");
        }
        assert_eq!(last[0]["unit"], "micro-g");
        assert_eq!(last[3]["unit"], "ppm");
        assert_eq!(last[6]["unit"], "arcsec");
        // The built-in truth is the documented one: 50 micro-g, 30 ppm, 10 arcsec.
        assert_eq!(last[0]["truth"].as_f64().unwrap().round(), 50.0);
        assert_eq!(last[3]["truth"].as_f64().unwrap().round(), 30.0);
        assert_eq!(last[6]["truth"].as_f64().unwrap().round(), 10.0);
    }
    let first = methods[0]["passes"][0]["quantities"].as_array().unwrap();
    let worst = first
        .iter()
        .map(|q| q["rel_error_pct"].as_f64().unwrap().abs())
        .fold(0.0, f64::max);
    assert!(worst > 1e-4, "paper pass 0: {worst:e} %");
    // The gyro part is that of the configuration as written.
    let text = String::from_utf8(fogcal().arg("verify").output().unwrap().stdout).unwrap();
    assert!(text.contains("truth: built-in navigation grade"), "{text}");
    assert!(
        text.contains("accelerometers, method traditional, pass 3"),
        "{text}"
    );

    // A configured truth (other values, a zero angle) and a latitude of -30 deg, both
    // alignments: that truth is the one reported, and the zero is held to its group's scale.
    let dir = tempdir();
    for alignment in ["reference", "sensors"] {
        let path = write_config(&dir, &format!("acc-{alignment}.toml"), |t| {
            let t = t
                .replacen("latitude_deg = 58.0", "latitude_deg = -30.0", 1)
                .replacen(
                    "[imu]",
                    "[truth.accelerometer]\nbias_ug = [-120.0, 15.0, 40.0]\nscale_factor_ppm = [-60.0, 25.0, 10.0]\nmisalignment_arcsec = { xy = -4.0, yx = 7.0, zx = 0.0, xz = 3.0, yz = -9.0, zy = 2.0 }\nvrw_m_s_sqrt_h = 0.05\n\n[imu]",
                    1,
                );
            t.replacen(
                "alignment = \"reference\"",
                &format!("alignment = \"{alignment}\""),
                1,
            )
        });
        let out = fogcal()
            .args(["verify", "--json", path.to_str().unwrap()])
            .output()
            .unwrap();
        assert!(
            out.status.success(),
            "{alignment}: {}",
            String::from_utf8_lossy(&out.stderr)
        );
        let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
        assert_eq!(v["accelerometer"]["truth"], "configuration");
        let last = &v["accelerometer"]["methods"][0]["passes"][3]["quantities"];
        assert_eq!(last[0]["truth"].as_f64().unwrap().round(), -120.0);
        assert!(last[9]["rel_error_pct"].is_null(), "acc_v_zx has truth 0");
        for m in ["paper", "traditional"] {
            let max = v["accelerometer"]["max_abs_rel_error_pct"][m]
                .as_f64()
                .unwrap();
            assert!(max <= 4.8e-10, "{alignment} {m}: {max}");
        }
    }
}
