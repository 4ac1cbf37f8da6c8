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
