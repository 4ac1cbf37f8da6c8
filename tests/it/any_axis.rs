//! Issue 14: any key of the sweep file as an axis. A grid point of an axis sweep is the file
//! with that value written in, bit for bit; a grid over non-noise keys (of unequal costs) gives
//! the same tables whatever the threads, a rerun, a resume after SIGKILL or a 3-shard merge;
//! bad axes are refused before anything is written, naming the axis and the key.

use std::path::Path;

use fogcal::config::AxisValue;

use crate::support::{
    Tables, assert_same_tables, checkpointed_units, fogcal, fogcal_ok,
    kill_after_two_checkpointed_units, p, smoke_with, table_bytes, tables, tempdir, text,
};

/// The smoke sweep at one noise level and 2 seeds, with `edits` and an `axis` appended.
fn sweep(dir: &Path, file: &str, edits: &[(&str, &str)], axis: &str) -> std::path::PathBuf {
    let mut all = vec![
        (
            "sigma_rad_s = { from = 1e-8, to = 1e-6, points = 3 }",
            "sigma_rad_s = [1e-7]",
        ),
        ("seeds = 4", "seeds = 2"),
    ];
    all.extend_from_slice(edits);
    let path = smoke_with(dir, file, &all);
    let text = std::fs::read_to_string(&path).unwrap() + axis;
    std::fs::write(&path, text).unwrap();
    path
}

/// The tables without what tells grid points apart (`sigma_index` and the axis columns): the
/// rows of one experiment.
fn rows_of(t: &Tables, point: u32) -> Tables {
    Tables {
        runs: t
            .runs
            .iter()
            .filter(|r| r.sigma_index == point)
            .cloned()
            .map(|mut r| {
                (r.sigma_index, r.axes) = (0, Vec::new());
                r
            })
            .collect(),
        estimates: t
            .estimates
            .iter()
            .filter(|r| r.sigma_index == point)
            .cloned()
            .map(|mut r| {
                (r.sigma_index, r.axes) = (0, Vec::new());
                r
            })
            .collect(),
        summary: t
            .summary
            .iter()
            .filter(|r| r.sigma_index == point)
            .cloned()
            .map(|mut r| {
                (r.sigma_index, r.axes) = (0, Vec::new());
                r
            })
            .collect(),
    }
}

#[test]
fn issue_14_a_grid_point_equals_a_run_of_the_file_with_its_value_written() {
    let dir = tempdir();
    // (axis key, the file's line, the same line with the swept value, the steps)
    let cases = [
        (
            "site.latitude_deg",
            "latitude_deg = 58.0",
            "latitude_deg = 30.0",
            "[58.0, 30.0]",
        ),
        (
            "truth.scale_factor.0",
            "scale_factor = [0.02297554,",
            "scale_factor = [1e-5,",
            "[0.02297554, 1e-5]",
        ),
        (
            "imu.rate_hz",
            "rate_hz = 50.0",
            "rate_hz = 100.0",
            "[50, 100]",
        ),
        (
            "run.autonomous_s",
            "autonomous_s = 120.0",
            "autonomous_s = 60.0",
            "[120, 60]",
        ),
        (
            "identification.polynomial_degree",
            "polynomial_degree = 10",
            "polynomial_degree = 7",
            "[10, 7]",
        ),
        (
            "run.yaw_reset",
            "autonomous_s = 120.0",
            "autonomous_s = 120.0\nyaw_reset = false",
            "[true, false]",
        ),
    ];
    for (i, (key, line, written, values)) in cases.iter().enumerate() {
        let axis = format!("\n[[axis]]\nname = \"x\"\nkeys = [\"{key}\"]\nvalues = {values}\n");
        // yaw_reset is optional: the axis needs it in the file.
        let base: &[(&str, &str)] = if *key == "run.yaw_reset" {
            &[(
                "autonomous_s = 120.0",
                "autonomous_s = 120.0\nyaw_reset = true",
            )]
        } else {
            &[]
        };
        let swept = sweep(dir.path(), &format!("axis-{i}.toml"), base, &axis);
        let direct = sweep(
            dir.path(),
            &format!("direct-{i}.toml"),
            &[(line, written)],
            "",
        );
        let (a, b) = (
            dir.path().join(format!("a{i}")),
            dir.path().join(format!("b{i}")),
        );
        fogcal_ok(["run", p(&swept), "--out", p(&a), "--quiet"]);
        fogcal_ok(["run", p(&direct), "--out", p(&b), "--quiet"]);
        let (grid, one) = (tables(&a), tables(&b));
        assert_same_tables(&rows_of(&grid, 1), &rows_of(&one, 0), key);
        // The other point is another experiment.
        assert_ne!(
            rows_of(&grid, 0).estimates,
            rows_of(&grid, 1).estimates,
            "{key}"
        );
        let column = &grid
            .estimates
            .iter()
            .find(|r| r.sigma_index == 1)
            .unwrap()
            .axes;
        assert_eq!(column.len(), 1);
        assert_eq!(column[0].0, "axis_x");
        let typed = match (&column[0].1, *key) {
            (AxisValue::Bool(b), "run.yaw_reset") => !b,
            (AxisValue::Number(_), k) => k != "run.yaw_reset",
            _ => false,
        };
        assert!(typed, "{key}: {:?}", column[0].1);
    }
}

/// Issue 16 with issue 14: the accelerometer truth is swept like any key. A grid point over
/// `truth.accelerometer.bias_ug.0` and over the velocity random walk equals, bit for bit, a run of
/// the file with the value written in, acc_* rows included.
#[test]
fn issue_16_accelerometer_keys_are_sweep_axes() {
    let dir = tempdir();
    let accelerometer = |bias_x: &str, vrw: &str| {
        format!(
            "[truth.accelerometer]\nbias_ug = [{bias_x}, -30.0, 20.0]\nscale_factor_ppm = [30.0, -20.0, 50.0]\n\
             misalignment_arcsec = {{ xy = 10.0, yx = -8.0, zx = 6.0, xz = -10.0, yz = 12.0, zy = -5.0 }}\n\
             vrw_m_s_sqrt_h = {vrw}\n\n[imu]"
        )
    };
    let base = accelerometer("50.0", "0.0");
    let axes = "\n[[axis]]\nname = \"acc_bias_x_ug\"\nkeys = [\"truth.accelerometer.bias_ug.0\"]\nvalues = [50.0, 500.0]\n\
                \n[[axis]]\nname = \"vrw\"\nkeys = [\"truth.accelerometer.vrw_m_s_sqrt_h\"]\nvalues = [0.0, 0.02]\n";
    let swept = sweep(dir.path(), "axes.toml", &[("[imu]", &base)], axes);
    let direct_text = accelerometer("500.0", "0.02");
    let direct = sweep(dir.path(), "direct.toml", &[("[imu]", &direct_text)], "");
    let (a, b) = (dir.path().join("a"), dir.path().join("b"));
    fogcal_ok(["run", p(&swept), "--out", p(&a), "--quiet"]);
    fogcal_ok(["run", p(&direct), "--out", p(&b), "--quiet"]);
    let (grid, one) = (tables(&a), tables(&b));
    // Points in the order of the axes, the last one varying fastest: (500, 0.02) is point 3.
    assert_same_tables(&rows_of(&grid, 3), &rows_of(&one, 0), "accelerometer axes");
    let acc_rows = |t: &Tables, point: u32| {
        t.estimates
            .iter()
            .filter(|r| r.sigma_index == point && r.quantity.name().starts_with("acc_"))
            .count()
    };
    assert!(
        acc_rows(&grid, 3) > 0,
        "the grid point has accelerometer rows"
    );
    assert_ne!(rows_of(&grid, 1).estimates, rows_of(&grid, 3).estimates);
}

/// A 2 x 2 grid over a string and a numeric key of unequal costs (600 s and 120 s), 3 seeds.
const GRID: &str = "
[[axis]]
name = \"alignment\"
keys = [\"run.alignment\"]
values = [\"reference\", \"sensors\"]

[[axis]]
name = \"t_s\"
keys = [\"run.autonomous_s\"]
values = [120, 600]
";

fn grid(dir: &Path) -> std::path::PathBuf {
    sweep(
        dir,
        "grid.toml",
        &[
            ("seeds = 2", "seeds = 3"),
            (
                "autonomous_s = 120.0",
                "alignment_s = 20.0\nautonomous_s = 120.0",
            ),
        ],
        GRID,
    )
}

#[test]
fn issue_14_a_grid_over_non_noise_keys_is_the_same_whatever_threads_resume_and_shards() {
    let dir = tempdir();
    let cfg = grid(dir.path());
    let run = |out: &Path, args: &[&str]| {
        let mut all = vec!["run", p(&cfg), "--out", p(out), "--quiet"];
        all.extend_from_slice(args);
        fogcal_ok(all)
    };
    let one = dir.path().join("t1");
    run(&one, &["--threads", "1"]);
    let reference = table_bytes(&one);
    for (name, args) in [
        ("t2", &["--threads", "2"][..]),
        ("again", &["--threads", "2"][..]),
    ] {
        let out = dir.path().join(name);
        run(&out, args);
        assert_eq!(table_bytes(&out), reference, "{name}");
    }
    // The columns: a String and a Float64 axis, in grid order (the first axis slowest).
    let t = tables(&one);
    let expected = |point: u32| {
        vec![
            (
                "axis_alignment".to_string(),
                AxisValue::Text(["reference", "sensors"][point as usize / 2].to_string()),
            ),
            (
                "axis_t_s".to_string(),
                AxisValue::Number([120.0, 600.0][point as usize % 2]),
            ),
        ]
    };
    assert!(
        t.estimates
            .iter()
            .all(|r| r.axes == expected(r.sigma_index))
    );
    assert!(t.summary.iter().all(|r| r.axes == expected(r.sigma_index)));
    assert_eq!(t.summary.iter().map(|r| r.sigma_index).max(), Some(3));

    // SIGKILL once some units are checkpointed, then --resume.
    let killed = dir.path().join("killed");
    // Batches of 2 units: the kill comes after a few, which finished out of plan order (the
    // longest first), so that the resume merges overlapping batches.
    if kill_after_two_checkpointed_units(&cfg, &killed, 2) {
        assert!(checkpointed_units(&killed) < 12);
    }
    run(&killed, &["--resume", "--threads", "2"]);
    // Every value bit for bit, and the files byte for byte: the merged tables' row groups have a
    // fixed size, so their bytes do not follow the checkpoint batches.
    assert_same_tables(&tables(&killed), &t, "a resume after SIGKILL");
    assert_eq!(table_bytes(&killed), reference, "a resume after SIGKILL");

    // Three shards of unequal costs, merged.
    let sharded = dir.path().join("sharded");
    for i in 0..3 {
        run(&sharded, &["--shard", &format!("{i}/3")]);
    }
    fogcal_ok(["merge", p(&sharded)]);
    assert_same_tables(&tables(&sharded), &t, "3 shards, merged");
    // The shards are balanced by cost: the 600-s units (cost 5) are not all in one shard.
    let held: Vec<usize> = (0..3)
        .map(|i| {
            let m = std::fs::read(sharded.join(format!("shards/{i}-of-3/shard.json"))).unwrap();
            let m: serde_json::Value = serde_json::from_slice(&m).unwrap();
            m["units"].as_array().unwrap().len()
        })
        .collect();
    assert_eq!(held.iter().sum::<usize>(), 12);
    assert_ne!(held, [4, 4, 4], "blocks by cost, not by count");
}

#[test]
fn issue_14_bad_axes_are_refused_naming_the_axis_and_the_key() {
    let dir = tempdir();
    let axis = |name: &str, keys: &str, values: &str| {
        format!("\n[[axis]]\nname = \"{name}\"\nkeys = [{keys}]\nvalues = {values}\n")
    };
    let cases: Vec<(String, Vec<&str>)> = vec![
        (
            axis("lat", "\"site.latitude_dg\"", "[10, 20]"),
            vec![
                "axis `lat`",
                "site.latitude_dg",
                "did you mean `site.latitude_deg`",
            ],
        ),
        (
            axis("reset", "\"run.autonomous_s\"", "[true, false]"),
            vec!["axis `reset`", "run.autonomous_s", "takes a number"],
        ),
        (
            axis(
                "alignment",
                "\"run.alignment\"",
                "[\"reference\", \"sensor\"]",
            ),
            vec!["axis `alignment`", "run.alignment", "sensor"],
        ),
        (
            axis("lat", "\"site.latitude_deg\"", "[30, 100]"),
            vec!["site.latitude_deg", "[-90, 90]", "axis `lat` = 100"],
        ),
        (
            axis("t", "\"run.autonomous_s\"", "[120, 120.01]"),
            vec![
                "run.autonomous_s",
                "whole number of samples",
                "axis `t` = 120.01",
            ],
        ),
        (
            axis(
                "degree",
                "\"identification.polynomial_degree\"",
                "[10, 10.5]",
            ),
            vec![
                "axis `degree`",
                "identification.polynomial_degree",
                "whole number",
            ],
        ),
        (
            axis(
                "pair",
                "\"imu.rate_hz\", \"identification.polynomial_degree\"",
                "[[50, 10], [100]]",
            ),
            vec!["axis `pair`", "imu.rate_hz", "tuple of 1", "2 values"],
        ),
        (
            axis("s", "\"noise.seeds\"", "[1, 2]"),
            vec!["axis `s`", "noise.seeds", "cannot be swept"],
        ),
        (
            axis("m", "\"noise.master_seed\"", "[1, 2]"),
            vec!["axis `m`", "noise.master_seed", "cannot be swept"],
        ),
        (
            axis(
                "t",
                "\"run.autonomous_s\", \"run.autonomous_s\"",
                "[60, 120]",
            ),
            vec!["axis `t`", "run.autonomous_s", "twice"],
        ),
        (
            axis("t", "\"run.autonomous_s\"", "[60, 120]")
                + &axis("u", "\"run.autonomous_s\"", "[60, 120]"),
            vec!["axis `u`", "run.autonomous_s", "twice"],
        ),
        (
            axis("sf", "\"truth.scale_factor\"", "[0.0, 0.1]"),
            vec!["axis `sf`", "truth.scale_factor", "truth.scale_factor.0"],
        ),
    ];
    for (i, (axes, expected)) in cases.iter().enumerate() {
        let cfg = sweep(dir.path(), &format!("bad-{i}.toml"), &[], axes);
        let out = dir.path().join("never");
        let o = fogcal()
            .arg("run")
            .arg(&cfg)
            .arg("--out")
            .arg(&out)
            .output()
            .unwrap();
        let err = text(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{axes}: {err}");
        for e in expected {
            assert!(err.contains(e), "{axes}: expected {e:?} in: {err}");
        }
        assert!(!err.contains("panick"), "{err}");
        assert!(!out.exists(), "{axes}: something was written");
    }
}
