//! Issue 7: noise parameters as sweep axes. The grid is sigma x the listed axes; `sigma_index`
//! indexes the grid point, and every table carries one `axis_<name>` column per axis.

use std::path::Path;

use fogcal::store::tables::{read_estimates, read_runs, read_summary};

use crate::support::{
    assert_same_tables, fogcal, fogcal_ok, p, smoke_with_noise, table_bytes, tables, tempdir, text,
    write,
};

/// The smoke sweep (50 Hz, 120 s) at one sigma, 2 seeds, with a 2 x 2 axis grid: bias
/// instability off/on, white correlation x-y off/on.
const AXES: &str = "sigma_rad_s = [1e-7]
seeds = 2
master_seed = 3
bias_instability = { sigma_deg_per_h = 0.0, tau_s = 60 }
white_correlation = [[1, 0, 0], [0, 1, 0], [0, 0, 1]]

[[axis]]
name = \"bi\"
keys = [\"noise.bias_instability.sigma_deg_per_h\"]
values = [0.0, 0.01]

[[axis]]
name = \"rho\"
keys = [\"noise.white_correlation.0.1\", \"noise.white_correlation.1.0\"]
values = [0.0, 0.6]
";

/// `fogcal run CFG --out OUT ARGS...`, which must succeed; its stdout.
fn run(cfg: &Path, out: &Path, args: &[&str]) -> String {
    let mut all = vec!["run", p(cfg), "--out", p(out)];
    all.extend_from_slice(args);
    text(&fogcal_ok(all).stdout)
}

#[test]
fn issue7_a_2x2_axis_grid_is_deterministic_and_labelled_in_every_table() {
    let dir = tempdir();
    let cfg = write(dir.path(), "axes.toml", &smoke_with_noise(AXES));
    let (one, two) = (dir.path().join("t1"), dir.path().join("t2"));
    let text = run(&cfg, &one, &["--threads", "1"]);
    run(&cfg, &two, &["--threads", "2", "--quiet"]);
    assert_eq!(
        table_bytes(&one),
        table_bytes(&two),
        "threads changed the tables"
    );

    // Grid order: sigma slowest, then the axes, the first axis slowest.
    let expected = |point: u32| {
        let (bi, rho) = (
            [0.0, 0.0, 0.01, 0.01][point as usize],
            [0.0, 0.6, 0.0, 0.6][point as usize],
        );
        vec![("axis_bi".to_string(), bi), ("axis_rho".to_string(), rho)]
    };
    let runs = read_runs(&one.join("runs.parquet")).unwrap();
    let est = read_estimates(&one.join("estimates.parquet")).unwrap();
    let summary = read_summary(&one.join("summary.parquet")).unwrap();
    assert!(runs.iter().all(|r| r.axes == expected(r.sigma_index)));
    assert!(est.iter().all(|r| r.axes == expected(r.sigma_index)));
    assert!(summary.iter().all(|r| r.axes == expected(r.sigma_index)));
    let points: std::collections::BTreeSet<u32> = est.iter().map(|r| r.sigma_index).collect();
    assert_eq!(points.into_iter().collect::<Vec<_>>(), [0, 1, 2, 3]);
    // The summary groups by grid point: one group per point, pass, method, solver, quantity,
    // each over the 2 seeds.
    let per_point = summary.iter().filter(|r| r.sigma_index == 0).count();
    assert_eq!(summary.len(), 4 * per_point);
    assert!(summary.iter().all(|r| r.n_total == 2));
    // The text summary shows the axis values.
    assert!(
        text.contains("axis_bi") && text.contains("axis_rho"),
        "{text}"
    );

    // Point 0 (both axes at 0) is the white-only sweep, bit for bit (common random numbers:
    // the white draws do not depend on the models); the other points differ.
    let white_cfg = write(
        dir.path(),
        "white.toml",
        &smoke_with_noise("sigma_rad_s = [1e-7]\nseeds = 2\nmaster_seed = 3\n"),
    );
    let white = dir.path().join("white");
    run(&white_cfg, &white, &["--quiet"]);
    let white_est = read_estimates(&white.join("estimates.parquet")).unwrap();
    let point = |p: u32| -> Vec<f64> {
        est.iter()
            .filter(|r| r.sigma_index == p)
            .map(|r| r.estimate)
            .collect()
    };
    assert_eq!(
        point(0),
        white_est.iter().map(|r| r.estimate).collect::<Vec<_>>()
    );
    for p in 1..4 {
        assert_ne!(point(p), point(0), "point {p}");
    }

    // --only by grid point, then --resume: the same tables.
    let partial = dir.path().join("partial");
    run(&cfg, &partial, &["--quiet", "--only", "point=3,seed=1"]);
    assert!(!partial.join("estimates.parquet").exists());
    run(&cfg, &partial, &["--quiet", "--resume"]);
    assert_eq!(table_bytes(&partial), table_bytes(&one));
}

#[test]
fn issue7_bad_axes_are_refused_naming_the_key() {
    let dir = tempdir();
    let cases = [
        // The parameter must be in the file for the axis to replace it.
        (
            "sigma_rad_s = [1e-7]\nseeds = 1\nmaster_seed = 1\n[[axis]]\nname = \"k\"\nkeys = [\"noise.rrw_deg_per_h_sqrt_h\"]\nvalues = [0.0]\n",
            "noise.rrw_deg_per_h_sqrt_h",
        ),
        (
            "sigma_rad_s = [1e-7]\nseeds = 1\nmaster_seed = 1\n[[axis]]\nname = \"s\"\nkeys = [\"noise.seeds\"]\nvalues = [2]\n",
            "axis[0].keys",
        ),
        (
            "sigma_rad_s = [1e-7]\nseeds = 1\nmaster_seed = 1\nwhite_correlation = [[1, 0, 0], [0, 1, 0], [0, 0, 1]]\n[[axis]]\nname = \"rho\"\nkeys = [\"noise.white_correlation.0.1\"]\nvalues = [0.5]\n",
            "not symmetric",
        ),
        (
            "sigma_rad_s = [1e-7]\nseeds = 1\nmaster_seed = 1\nbias_instability = { sigma_deg_per_h = 0.01, tau_s = 10 }\n[[axis]]\nname = \"tau\"\nkeys = [\"noise.bias_instability.tau_s\"]\nvalues = [10, -1]\n",
            "axis `tau` = -1",
        ),
        (
            "sigma_rad_s = [1e-7]\nseeds = 1\nmaster_seed = 1\n[[axis]]\nname = \"Bad Name\"\nkeys = [\"noise.x\"]\nvalues = [1]\n",
            "axis[0].name",
        ),
    ];
    for (noise, expected) in cases {
        let cfg = write(dir.path(), "bad.toml", &smoke_with_noise(noise));
        let out = dir.path().join("never");
        let o = fogcal()
            .arg("run")
            .arg(&cfg)
            .arg("--out")
            .arg(&out)
            .output()
            .unwrap();
        assert_eq!(o.status.code(), Some(2), "{noise}");
        let err = String::from_utf8_lossy(&o.stderr);
        assert!(err.contains(expected), "{expected}: {err}");
        assert!(!out.exists());
    }
}

#[test]
fn issue7_shards_of_an_axis_grid_merge_to_the_unsharded_tables() {
    let dir = tempdir();
    let cfg = write(dir.path(), "axes.toml", &smoke_with_noise(AXES));
    let whole = dir.path().join("whole");
    run(&cfg, &whole, &["--quiet"]);
    let sharded = dir.path().join("sharded");
    for i in 0..3 {
        run(&cfg, &sharded, &["--quiet", "--shard", &format!("{i}/3")]);
    }
    fogcal_ok(["merge", p(&sharded)]);
    let merged = tables(&sharded);
    assert!(merged.estimates.iter().any(|r| r.axes[0].1 == 0.01));
    assert_same_tables(
        &merged,
        &tables(&whole),
        "3 shards of the axis grid, merged",
    );
}
