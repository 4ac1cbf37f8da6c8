//! Issue 18: the vector width of the simulation kernels, end to end. `fogcal run --lanes 2`,
//! `--lanes 4`, `--lanes 8`, `--lanes 16`, `FOGCAL_LANES` and the default (the CPU's) write the same
//! tables, bit for bit, and `manifest.json` records the width each used; bad widths are refused.

use std::path::Path;
use std::process::{Command, Output};

use crate::support::{assert_same_tables, manifest, tables, text};
use fogcal::model::lanes::Width;

const SMOKE: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/sweeps/smoke.toml");

/// `fogcal run sweeps/smoke.toml --out OUT --quiet EXTRA...` with `FOGCAL_LANES` set to `env`
/// (or removed).
fn run(out: &Path, extra: &[&str], env: Option<&str>) -> Output {
    let mut cmd = Command::new(env!("CARGO_BIN_EXE_fogcal"));
    cmd.args(["run", SMOKE, "--quiet", "--out"])
        .arg(out)
        .args(extra);
    match env {
        Some(v) => cmd.env("FOGCAL_LANES", v),
        None => cmd.env_remove("FOGCAL_LANES"),
    };
    cmd.output().expect("fogcal starts")
}

fn run_ok(out: &Path, extra: &[&str], env: Option<&str>) {
    let o = run(out, extra, env);
    assert!(
        o.status.success(),
        "fogcal run {extra:?} (FOGCAL_LANES {env:?}): {}\n{}",
        o.status,
        text(&o.stderr)
    );
}

fn lanes_of(dir: &Path) -> u64 {
    manifest(dir)["simd_lanes"]
        .as_u64()
        .expect("manifest.json: simd_lanes is an unsigned integer")
}

#[test]
fn issue_18_every_width_writes_the_same_tables() {
    let dir = tempfile::tempdir().unwrap();
    let default = dir.path().join("default");
    run_ok(&default, &[], None);
    assert_eq!(lanes_of(&default), Width::detect().lanes() as u64);
    let reference = tables(&default);
    for lanes in ["2", "4", "8", "16"] {
        let out = dir.path().join(format!("lanes-{lanes}"));
        run_ok(&out, &["--lanes", lanes], None);
        assert_eq!(lanes_of(&out).to_string(), lanes);
        assert_same_tables(
            &reference,
            &tables(&out),
            &format!("--lanes {lanes} vs default"),
        );
    }
    // The environment variable, and the flag before it.
    let env = dir.path().join("env-8");
    run_ok(&env, &[], Some("8"));
    assert_eq!(lanes_of(&env), 8);
    assert_same_tables(&reference, &tables(&env), "FOGCAL_LANES=8 vs default");
    let both = dir.path().join("flag-2-env-8");
    run_ok(&both, &["--lanes", "2"], Some("8"));
    assert_eq!(lanes_of(&both), 2);
}

#[test]
fn issue_18_bad_widths_are_refused() {
    let dir = tempfile::tempdir().unwrap();
    let o = run(&dir.path().join("flag"), &["--lanes", "3"], None);
    assert_eq!(o.status.code(), Some(2), "{}", text(&o.stderr));
    assert!(
        text(&o.stderr).contains("2, 4, 8 or 16"),
        "{}",
        text(&o.stderr)
    );
    let out = dir.path().join("env");
    let o = run(&out, &[], Some("32"));
    assert_eq!(o.status.code(), Some(2), "{}", text(&o.stderr));
    let err = text(&o.stderr);
    assert!(
        err.contains("FOGCAL_LANES") && err.contains("2, 4, 8 or 16"),
        "{err}"
    );
    assert!(!out.exists(), "nothing is written for a bad width");
}
