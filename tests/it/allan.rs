//! Issue 7: `fogcal allan` as a user runs it: the table matches the theory of the configured
//! noise models, the figure is written, bad input is refused with the key or flag named.

use crate::support::{SMOKE_SIGMAS, fogcal, smoke_with, tempdir};

/// The smoke sweep (50 Hz) with white noise, bias instability, rate random walk and a
/// quantization whose quantum (1.7e-8 rad) is below the per-sample white angle noise
/// (sigma dt = 2e-8 rad), so that the rounding errors are random and sqrt(3) Q / tau holds.
fn config(dir: &tempfile::TempDir, noise: &str) -> std::path::PathBuf {
    smoke_with(dir.path(), "noise.toml", &[(SMOKE_SIGMAS, noise)])
}

const ALL_MODELS: &str = "sigma_rad_s = [1e-6]
bias_instability = { sigma_deg_per_h = [0.003, 0.004, 0.002], tau_s = 20 }
rrw_deg_per_h_sqrt_h = 0.01
quantization_arcsec = 0.001";

#[test]
#[allow(clippy::needless_range_loop)] // axes and models are indices of the row arrays
fn issue7_allan_table_matches_the_theory_of_every_configured_model() {
    let dir = tempdir();
    let cfg = config(&dir, ALL_MODELS);
    let out = dir.path().join("allan");
    let run = fogcal()
        .arg("allan")
        .arg(&cfg)
        .arg("--out")
        .arg(&out)
        .args(["--duration-s", "4000"])
        .output()
        .unwrap();
    assert!(
        run.status.success(),
        "{}",
        String::from_utf8_lossy(&run.stderr)
    );
    let text = String::from_utf8(run.stdout).unwrap();
    assert!(text.contains("Allan deviation, deg/h"), "{text}");
    let rows = fogcal::store::tables::read_allan(&out.join("allan.parquet")).unwrap();
    assert!(rows.len() > 40, "{} rows", rows.len());
    let mut checked = 0;
    for r in &rows {
        // Each model is present where configured, and the total is their root sum of squares.
        let t = r
            .theory_rad_s
            .as_ref()
            .expect("a simulated record has its theory");
        for i in 0..3 {
            assert!(t[0][i] > 0.0 && t[1][i] > 0.0 && t[2][i] > 0.0 && t[3][i] > 0.0);
            let rss = (0..4).map(|k| t[k][i] * t[k][i]).sum::<f64>().sqrt();
            assert!((t[4][i] / rss - 1.0).abs() < 1e-12);
        }
        assert_eq!(r.clusters as usize, 200_000 / r.m as usize);
        if r.clusters < 16 {
            continue;
        }
        // 4 standard deviations of an estimate from `clusters` independent clusters.
        let tol = 4.0 / (2.0 * (r.clusters as f64 - 1.0)).sqrt();
        for i in 0..3 {
            let rel = r.adev_rad_s[i] / t[4][i] - 1.0;
            assert!(
                rel.abs() < tol,
                "tau {} axis {i}: {rel:+.4} vs {tol:.4}",
                r.tau_s
            );
            checked += 1;
        }
    }
    assert!(checked > 100, "{checked}");
    let svg = std::fs::read_to_string(out.join("allan.svg")).unwrap();
    assert!(svg.starts_with("<svg") && svg.contains("configured noise"));
    // Nothing else, and no temporary file, is left in the folder.
    let mut names: Vec<_> = std::fs::read_dir(&out)
        .unwrap()
        .map(|e| e.unwrap().file_name().into_string().unwrap())
        .collect();
    names.sort();
    assert_eq!(names, ["allan.parquet", "allan.svg", "noise.toml"]);
}

#[test]
fn issue7_allan_refuses_bad_input_naming_the_key_or_flag() {
    let dir = tempdir();
    let cases: [(String, &[&str], &str); 4] = [
        (
            ALL_MODELS.to_string(),
            &["--duration-s", "0.01"],
            "--duration-s",
        ),
        (ALL_MODELS.to_string(), &["--point", "3"], "--point 3"),
        (
            "sigma_rad_s = [1e-6]\nwhite_correlation = [[1, 1, 0], [1, 1, 0], [0, 0, 1]]".into(),
            &[],
            "noise.white_correlation",
        ),
        (
            "sigma_rad_s = [1e-6]\nbias_instability = { sigma_deg_per_h = 0.01, tau_s = -1 }"
                .into(),
            &[],
            "noise.bias_instability.tau_s",
        ),
    ];
    for (noise, args, expected) in cases {
        let cfg = config(&dir, &noise);
        let out = dir.path().join("never");
        let run = fogcal()
            .arg("allan")
            .arg(&cfg)
            .arg("--out")
            .arg(&out)
            .args(args)
            .output()
            .unwrap();
        assert_eq!(run.status.code(), Some(2), "{noise} {args:?}");
        let err = String::from_utf8_lossy(&run.stderr);
        assert!(err.contains(expected), "{expected}: {err}");
        assert!(!out.exists(), "{}", out.display());
    }
}

/// The round-trip record of issue 19: 50 Hz, 40 000 s (2e6 samples), white noise N =
/// 4.86e-4 deg/sqrt(h), quantization Q = 0.001 arcsec (its quantum 1.7e-8 rad below the
/// per-sample white angle noise 2e-8 rad, so that the rounding is random), bias instability as
/// Gauss-Markov sigma = 0.042 deg/h, Tc = 6 s (its peak three times the white noise there) and
/// rate random walk K = 0.038 deg/h/sqrt(h) (above the Gauss-Markov tail from about 400 s on):
/// each term dominates a range of averaging times.
const ROUND_TRIP_NOISE: &str = "sigma_rad_s = [1e-6]
bias_instability = { sigma_deg_per_h = 0.042, tau_s = 6 }
rrw_deg_per_h_sqrt_h = 0.038
quantization_arcsec = 0.001";
const ROUND_TRIP_DURATION_S: f64 = 40_000.0;

/// The true parameters of the round-trip record in the units of `fogcal allan`'s report:
/// N deg/sqrt(h), B deg/h, Gauss-Markov sigma deg/h and Tc s, K deg/h/sqrt(h), Q arcsec.
fn round_trip_truth() -> [(&'static str, f64); 6] {
    let n = 1e-6 * 0.02f64.sqrt() / fogcal::model::units::arw_deg_sqrt_h_to_rad_sqrt_s(1.0);
    [
        ("N", n),
        ("B", 0.042 * fogcal::analysis::allan::theory::B_PER_GM_SIGMA),
        ("GM sigma", 0.042),
        ("Tc", 6.0),
        ("K", 0.038),
        ("Q", 0.001),
    ]
}

/// One reported parameter: value, lower and upper end of its 68 % interval, resolved.
type Reported = (f64, Option<f64>, f64, bool);

/// The parameters of one axis in the order of [`round_trip_truth`].
fn reported(a: &fogcal::analysis::allan::noise_block::AxisNoise) -> [Reported; 6] {
    let p = |p: &fogcal::analysis::allan::noise_block::Param| (p.value, p.lo, p.hi, p.resolved);
    [
        p(&a.arw_deg_sqrt_h),
        p(&a.bias_instability_deg_per_h),
        p(&a.gm_sigma_deg_per_h),
        p(&a.gm_tau_s),
        p(&a.rrw_deg_per_h_sqrt_h),
        p(&a.quantization_arcsec),
    ]
}

fn round_trip_config(seed: u64) -> fogcal::config::Config {
    let smoke = std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/sweeps/smoke.toml"))
        .unwrap()
        .replace(
            "sigma_rad_s = { from = 1e-8, to = 1e-6, points = 3 }",
            ROUND_TRIP_NOISE,
        )
        .replace("master_seed = 7", &format!("master_seed = {seed}"));
    fogcal::config::Config::from_toml(&smoke, "round trip").unwrap()
}

/// Issue 19: over 200 seeds (600 axes), the 68 % interval of every fitted parameter covers the
/// truth in 68 % +- 6 % of the records (3 binomial standard deviations of 600 trials are 5.7 %;
/// a record where a term is not resolved has no interval and counts as not covered), and every
/// parameter is resolved in at least 99 % of them. Run by .ci/run (about 2 minutes of CPU on 2
/// cores in the test profile).
#[test]
#[ignore = "200 records of 2e6 samples: run explicitly (.ci/run does)"]
fn issue19_fitted_intervals_cover_the_truth_in_68_percent_of_200_seeds() {
    use rayon::prelude::*;
    let truth = round_trip_truth();
    let seeds: Vec<u64> = (0..200).map(|i| 19_000 + i).collect();
    let per_seed: Vec<Vec<[Reported; 6]>> = seeds
        .par_iter()
        .map(|&seed| {
            let cfg = round_trip_config(seed);
            let an = fogcal::analysis::allan::analyse::analyse_simulated(
                &cfg,
                0,
                ROUND_TRIP_DURATION_S,
                None,
            )
            .unwrap();
            fogcal::analysis::allan::noise_block::axes(&an.fits)
                .iter()
                .map(reported)
                .collect()
        })
        .collect();
    let trials = per_seed.iter().flatten().count();
    assert_eq!(trials, 600);
    let mut table =
        String::from("parameter  truth  coverage  median rel. error  median rel. half-width\n");
    let mut failures = Vec::new();
    for (k, (name, t)) in truth.iter().enumerate() {
        let all: Vec<_> = per_seed.iter().flatten().map(|r| r[k]).collect();
        let unresolved = all.iter().filter(|r| !r.3).count();
        let covered = all
            .iter()
            .filter(|r| r.1.is_some_and(|lo| lo <= *t && *t <= r.2))
            .count();
        let coverage = covered as f64 / trials as f64;
        let mut err: Vec<f64> = all.iter().map(|r| (r.0 / t - 1.0).abs()).collect();
        let mut half: Vec<f64> = all
            .iter()
            .filter_map(|r| r.1.map(|lo| (r.2 - lo) / 2.0 / t))
            .collect();
        err.sort_by(f64::total_cmp);
        half.sort_by(f64::total_cmp);
        table += &format!(
            "{name:>9}  {t:.4e}  {:5.1} %  {:.2e}  {:.2e}  (unresolved in {unresolved})\n",
            100.0 * coverage,
            err[err.len() / 2],
            half.get(half.len() / 2).copied().unwrap_or(f64::NAN)
        );
        if unresolved > trials / 100 || (coverage - 0.6827).abs() > 0.06 {
            failures.push(*name);
        }
    }
    eprintln!("{table}");
    assert!(
        failures.is_empty(),
        "coverage off for {failures:?}:\n{table}"
    );
}

/// A CSV record of `n` rows at 100 Hz (a deterministic pseudo-random signal), with `edit`
/// applied to each row's fields `[t_s, gx, gy, gz]` (as text).
fn csv_record(
    dir: &std::path::Path,
    name: &str,
    n: usize,
    edit: impl Fn(usize, &mut [String; 4]),
) -> std::path::PathBuf {
    let mut text = String::from("t_s,gx_rad_s,gy_rad_s,gz_rad_s\n");
    for k in 0..n {
        let v = |a: usize| ((k * 7919 + a * 104_729) % 997) as f64 * 1e-8 - 5e-6;
        let mut row = [
            format!("{:e}", k as f64 * 0.01),
            format!("{:e}", v(0)),
            format!("{:e}", v(1)),
            format!("{:e}", v(2)),
        ];
        edit(k, &mut row);
        text += &row.join(",");
        text += "\n";
    }
    let p = dir.join(name);
    std::fs::write(&p, text).unwrap();
    p
}

fn allan(args: &[&std::ffi::OsStr]) -> std::process::Output {
    fogcal().arg("allan").args(args).output().unwrap()
}

fn os(s: &str) -> &std::ffi::OsStr {
    std::ffi::OsStr::new(s)
}

/// Issue 19: every bad input is refused with exit status 2, a message naming the row or the
/// column (or the flag), and nothing written.
#[test]
fn issue19_bad_records_exit_2_naming_row_or_column_and_write_nothing() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let missing = {
        let p = d.join("missing.csv");
        std::fs::write(&p, "t_s,gx_rad_s,gy_rad_s\n0,1,2\n").unwrap();
        p
    };
    let no_time = {
        let p = d.join("no_time.csv");
        std::fs::write(&p, "gx_rad_s,gy_rad_s,gz_rad_s\n0,1,2\n1,2,3\n").unwrap();
        p
    };
    let cases: Vec<(std::path::PathBuf, Vec<&str>, &str)> = vec![
        (missing, vec![], "no column `gz_rad_s`"),
        (
            csv_record(d, "nan.csv", 200, |k, r| {
                if k == 4 {
                    r[2] = "NaN".into()
                }
            }),
            vec![],
            "row 5 (line 6), column `gy_rad_s`: NaN",
        ),
        (
            csv_record(d, "inf.csv", 200, |k, r| {
                if k == 9 {
                    r[3] = "-inf".into()
                }
            }),
            vec![],
            "row 10 (line 11), column `gz_rad_s`: -inf",
        ),
        (
            csv_record(d, "text.csv", 200, |k, r| {
                if k == 2 {
                    r[1] = "1.2.3".into()
                }
            }),
            vec![],
            "row 3 (line 4), column `gx_rad_s`: \"1.2.3\" is not a number",
        ),
        (
            csv_record(d, "back.csv", 200, |k, r| {
                if k == 50 {
                    r[0] = "0.3".into()
                }
            }),
            vec![],
            "row 51, column `t_s`: 0.3 s is not after the previous time stamp 0.49 s",
        ),
        (
            csv_record(d, "jitter.csv", 200, |k, r| {
                if k >= 120 {
                    r[0] = format!("{:e}", k as f64 * 0.01 + 0.0005)
                }
            }),
            vec![],
            "row 121, column `t_s`: the interval",
        ),
        (
            csv_record(d, "gap.csv", 200, |k, r| {
                if k >= 100 {
                    r[0] = format!("{:e}", k as f64 * 0.01 + 0.02)
                }
            }),
            vec![],
            "row 101, column `t_s`: a gap of",
        ),
        (
            csv_record(d, "few.csv", 4, |_, _| {}),
            vec![],
            "4 samples; an Allan analysis needs at least 5",
        ),
        (
            no_time,
            vec![],
            "no column `t_s`: give the sample rate with --rate-hz",
        ),
        (
            csv_record(d, "ok.csv", 200, |_, _| {}),
            vec!["--max-jitter", "0"],
            "--max-jitter 0",
        ),
        (
            csv_record(d, "ok2.csv", 200, |_, _| {}),
            vec!["--columns", "a,b"],
            "--columns \"a,b\": give three column names",
        ),
        (
            csv_record(d, "ok3.csv", 200, |_, _| {}),
            vec!["--units", "deg/h"],
            "no column `gx_deg_h`",
        ),
        (
            csv_record(d, "ok4.csv", 200, |_, _| {}),
            vec!["--rate-hz=-5"],
            "--rate-hz -5",
        ),
        (
            csv_record(d, "ok5.csv", 200, |_, _| {}),
            vec!["--rate-hz", "50"],
            "off the sample interval",
        ),
    ];
    for (file, extra, expected) in cases {
        let out = d.join("never");
        let mut args: Vec<&std::ffi::OsStr> = vec![
            os("--input"),
            file.as_os_str(),
            os("--out"),
            out.as_os_str(),
        ];
        args.extend(extra.iter().map(|s| os(s)));
        let run = allan(&args);
        let err = String::from_utf8_lossy(&run.stderr);
        assert_eq!(run.status.code(), Some(2), "{}: {err}", file.display());
        assert!(
            err.contains(expected),
            "{}: expected {expected:?} in {err}",
            file.display()
        );
        assert!(
            !out.exists(),
            "{}: {} was written",
            file.display(),
            out.display()
        );
    }
    // A gap refused names the way out; split, the record is analysed in two segments.
    let gap = d.join("gap.csv");
    let run = allan(&[
        os("--input"),
        gap.as_os_str(),
        os("--out"),
        d.join("never").as_os_str(),
    ]);
    assert!(String::from_utf8_lossy(&run.stderr).contains("--gaps split"));
    let out = d.join("split");
    let run = allan(&[
        os("--input"),
        gap.as_os_str(),
        os("--gaps"),
        os("split"),
        os("--out"),
        out.as_os_str(),
    ]);
    let text = String::from_utf8_lossy(&run.stdout);
    assert!(
        run.status.success(),
        "{}",
        String::from_utf8_lossy(&run.stderr)
    );
    assert!(
        text.contains("2 segments split at the gaps before rows 101"),
        "{text}"
    );
    let rows = fogcal::store::tables::read_allan(&out.join("allan.parquet")).unwrap();
    // Clusters of each segment (100 samples each), never across the gap.
    assert_eq!(rows[0].clusters, 200);
    assert_eq!(rows.iter().find(|r| r.m == 10).unwrap().clusters, 20);
}

/// Issue 19: bad Parquet records name the row and the column too.
#[test]
fn issue19_bad_parquet_records_name_row_and_column() {
    use polars::prelude::*;
    let dir = tempfile::tempdir().unwrap();
    let write = |name: &str, mut df: DataFrame| {
        let p = dir.path().join(name);
        ParquetWriter::new(std::fs::File::create(&p).unwrap())
            .finish(&mut df)
            .unwrap();
        p
    };
    let n = 100;
    let ramp: Vec<f64> = (0..n).map(|k| (k % 7) as f64 * 1e-6).collect();
    let mut with_null: Vec<Option<f64>> = ramp.iter().copied().map(Some).collect();
    with_null[41] = None;
    let null = write(
        "null.parquet",
        df!("gx_rad_s" => ramp.clone(), "gy_rad_s" => with_null, "gz_rad_s" => ramp.clone())
            .unwrap(),
    );
    let mut nan = ramp.clone();
    nan[60] = f64::NAN;
    let nan = write(
        "nan.parquet",
        df!("gx_rad_s" => ramp.clone(), "gy_rad_s" => ramp.clone(), "gz_rad_s" => nan).unwrap(),
    );
    let text = write(
        "text.parquet",
        df!("gx_rad_s" => vec!["a"; n], "gy_rad_s" => ramp.clone(), "gz_rad_s" => ramp.clone())
            .unwrap(),
    );
    for (file, expected) in [
        (null, "row 42, column `gy_rad_s`: null"),
        (nan, "row 61, column `gz_rad_s`: NaN"),
        (text, "column `gx_rad_s` is str, not a number"),
    ] {
        let out = dir.path().join("never");
        let run = allan(&[
            os("--input"),
            file.as_os_str(),
            os("--rate-hz"),
            os("100"),
            os("--out"),
            out.as_os_str(),
        ]);
        let err = String::from_utf8_lossy(&run.stderr);
        assert_eq!(run.status.code(), Some(2), "{err}");
        assert!(err.contains(expected), "{expected}: {err}");
        assert!(!out.exists());
    }
}

/// Issue 13 item 13: `allan` keeps to the output-folder rules of `run` and `plot`, and writes
/// SVG or PNG.
#[test]
fn issue13_allan_refuses_folders_that_are_not_its_own_and_overwrites_with_force() {
    let dir = tempfile::tempdir().unwrap();
    let rec = csv_record(dir.path(), "r.csv", 3000, |_, _| {});
    let out = dir.path().join("out");
    let go = |extra: &[&str]| {
        let mut args: Vec<&std::ffi::OsStr> =
            vec![os("--input"), rec.as_os_str(), os("--out"), out.as_os_str()];
        args.extend(extra.iter().map(|s| os(s)));
        allan(&args)
    };
    let names = || {
        let mut n: Vec<String> = std::fs::read_dir(&out)
            .unwrap()
            .map(|e| e.unwrap().file_name().into_string().unwrap())
            .collect();
        n.sort();
        n
    };
    assert!(go(&[]).status.success());
    assert_eq!(names(), ["allan.parquet", "allan.svg", "noise.toml"]);
    let again = go(&[]);
    assert_eq!(again.status.code(), Some(2));
    assert!(
        String::from_utf8_lossy(&again.stderr)
            .contains("holds an earlier output of fogcal allan: use --force")
    );
    // --force with another format: the old figure goes, the new one comes.
    let png = go(&["--force", "--format", "png"]);
    assert!(
        png.status.success(),
        "{}",
        String::from_utf8_lossy(&png.stderr)
    );
    assert_eq!(names(), ["allan.parquet", "allan.png", "noise.toml"]);
    let bytes = std::fs::read(out.join("allan.png")).unwrap();
    assert_eq!(&bytes[1..4], b"PNG");
    // A folder holding anything else is not allan's: refused, even with --force.
    std::fs::write(out.join("notes.txt"), "mine").unwrap();
    for extra in [&[][..], &["--force"][..]] {
        let r = go(extra);
        assert_eq!(r.status.code(), Some(2));
        let err = String::from_utf8_lossy(&r.stderr);
        assert!(
            err.contains("is not empty and is not the output of fogcal allan (it holds notes.txt)"),
            "{err}"
        );
    }
    assert_eq!(
        std::fs::read_to_string(out.join("notes.txt")).unwrap(),
        "mine"
    );
}

/// Issue 19, records out and in: `allan CONFIG --record FILE` writes the simulated record, and
/// `allan --input FILE` analyses it as the simulation did: the same Allan deviation (to rounding:
/// the file's mean is removed instead of nothing), every parameter recovered within three
/// half-widths of its 68 % interval (the 68 % statement is the coverage test's), and a noise.toml
/// that is a valid [noise] table of a sweep with the fitted values.
#[test]
fn issue19_round_trip_through_a_record_file_recovers_the_noise() {
    let dir = tempfile::tempdir().unwrap();
    let cfg = config(&dir, ROUND_TRIP_NOISE);
    let rec = dir.path().join("rec.parquet");
    let sim = dir.path().join("sim");
    let run = fogcal()
        .args(["allan"])
        .arg(&cfg)
        .args([
            "--duration-s",
            &ROUND_TRIP_DURATION_S.to_string(),
            "--json",
            "--out",
        ])
        .arg(&sim)
        .arg("--record")
        .arg(&rec)
        .output()
        .unwrap();
    assert!(
        run.status.success(),
        "{}",
        String::from_utf8_lossy(&run.stderr)
    );
    let from_input = dir.path().join("input");
    let run = allan(&[
        os("--input"),
        rec.as_os_str(),
        os("--json"),
        os("--out"),
        from_input.as_os_str(),
    ]);
    assert!(
        run.status.success(),
        "{}",
        String::from_utf8_lossy(&run.stderr)
    );
    let json: serde_json::Value = serde_json::from_slice(&run.stdout).unwrap();
    assert_eq!(json["samples"], 2_000_000);
    assert_eq!(json["sampling"]["dt_from_time_stamps"], true);
    let a = fogcal::store::tables::read_allan(&sim.join("allan.parquet")).unwrap();
    let b = fogcal::store::tables::read_allan(&from_input.join("allan.parquet")).unwrap();
    assert_eq!(a.len(), b.len());
    for (x, y) in a.iter().zip(&b) {
        assert_eq!((x.m, x.stride, x.clusters), (y.m, y.stride, y.clusters));
        assert!(
            (x.tau_s / y.tau_s - 1.0).abs() < 1e-9,
            "{} {}",
            x.tau_s,
            y.tau_s
        );
        for i in 0..3 {
            assert!(
                (x.adev_rad_s[i] / y.adev_rad_s[i] - 1.0).abs() < 1e-9,
                "tau {}",
                x.tau_s
            );
        }
        assert!(y.theory_rad_s.is_none() && x.theory_rad_s.is_some());
    }
    // The parameters from the recorded file, against the configured truth.
    let truth = round_trip_truth();
    let keys = [
        "arw_deg_sqrt_h",
        "bias_instability_deg_per_h",
        "gm_sigma_deg_per_h",
        "gm_tau_s",
        "rrw_deg_per_h_sqrt_h",
        "quantization_arcsec",
    ];
    for axis in json["axes"].as_array().unwrap() {
        for ((name, t), key) in truth.iter().zip(keys) {
            let p = &axis[key];
            assert_eq!(p["resolved"], true, "{name}: {p}");
            let (v, lo, hi) = (
                p["value"].as_f64().unwrap(),
                p["lo"].as_f64().unwrap(),
                p["hi"].as_f64().unwrap(),
            );
            assert!(lo < v && v < hi, "{name}: {p}");
            assert!(
                (v - t).abs() < 3.0 * (hi - lo) / 2.0,
                "{name} axis {}: {v} [{lo}, {hi}], truth {t}",
                axis["axis"]
            );
        }
        assert_eq!(axis["rate_ramp_deg_per_h2"]["resolved"], false);
    }
    // noise.toml pasted into the sweep in place of its [noise] table: valid, and the values.
    let block = std::fs::read_to_string(from_input.join("noise.toml")).unwrap();
    assert_eq!(block, json["noise_toml"].as_str().unwrap());
    let smoke = std::fs::read_to_string(&cfg).unwrap();
    let pasted = format!("{}{block}", &smoke[..smoke.find("[noise]").unwrap()]);
    let sweep = dir.path().join("pasted.toml");
    std::fs::write(&sweep, &pasted).unwrap();
    let c = fogcal::config::Config::from_file(&sweep).unwrap_or_else(|e| panic!("{e}\n{block}"));
    let gm = c.points[0].spec.noise_model.bias_instability.unwrap();
    let x = &json["axes"][0];
    let deg_h = fogcal::model::units::deg_per_h_to_rad_per_s;
    assert!(
        (gm.sigma_rad_s[0] / deg_h(x["gm_sigma_deg_per_h"]["value"].as_f64().unwrap()) - 1.0).abs()
            < 1e-4
    );
    assert!((gm.tau_s[0] / x["gm_tau_s"]["value"].as_f64().unwrap() - 1.0).abs() < 1e-4);
    assert!(c.points[0].spec.noise_model.rate_random_walk.is_some());
    assert!(c.points[0].spec.noise_model.quantization_rad.is_some());
    // And the pasted sweep runs through `fogcal verify`'s validation as a whole file.
    let v = fogcal().arg("verify").arg(&sweep).output().unwrap();
    assert_ne!(
        v.status.code(),
        Some(2),
        "{}",
        String::from_utf8_lossy(&v.stderr)
    );
}

/// Issue 19: a record is the same numbers in CSV and Parquet, and in every unit: rates in rad/s,
/// deg/h and angle increments in arcsec give the same Allan deviation and the same fit.
#[test]
fn issue19_csv_parquet_and_units_give_the_same_analysis() {
    let dir = tempfile::tempdir().unwrap();
    let cfg = config(&dir, ALL_MODELS);
    let mut outs = Vec::new();
    for name in ["rec.csv", "rec.parquet"] {
        let rec = dir.path().join(name);
        let run = fogcal()
            .arg("allan")
            .arg(&cfg)
            .args(["--duration-s", "600", "--out"])
            .arg(dir.path().join(format!("sim-{name}")))
            .arg("--record")
            .arg(&rec)
            .output()
            .unwrap();
        assert!(
            run.status.success(),
            "{}",
            String::from_utf8_lossy(&run.stderr)
        );
        let out = dir.path().join(format!("in-{name}"));
        assert!(
            allan(&[os("--input"), rec.as_os_str(), os("--out"), out.as_os_str()])
                .status
                .success()
        );
        outs.push(fogcal::store::tables::read_allan(&out.join("allan.parquet")).unwrap());
    }
    assert_eq!(
        outs[0], outs[1],
        "CSV and Parquet copies of a record analyse bit for bit alike"
    );
    // The CSV in deg/h and as arcsec increments per sample (50 Hz), renamed columns.
    let text = std::fs::read_to_string(dir.path().join("rec.csv")).unwrap();
    let rad_to_deg_h = fogcal::model::units::rad_per_s_to_deg_per_h(1.0);
    let rad_to_arcsec = 1.0 / fogcal::model::units::arcsec_to_rad(1.0);
    let mut deg_h = String::from("t_s,gx_deg_h,gy_deg_h,gz_deg_h\n");
    let mut inc = String::from("a,b,c\n");
    for line in text.lines().skip(1) {
        let v: Vec<f64> = line.split(',').map(|s| s.parse().unwrap()).collect();
        deg_h += &format!(
            "{:e},{:e},{:e},{:e}\n",
            v[0],
            v[1] * rad_to_deg_h,
            v[2] * rad_to_deg_h,
            v[3] * rad_to_deg_h
        );
        inc += &format!(
            "{:e},{:e},{:e}\n",
            v[1] * 0.02 * rad_to_arcsec,
            v[2] * 0.02 * rad_to_arcsec,
            v[3] * 0.02 * rad_to_arcsec
        );
    }
    std::fs::write(dir.path().join("deg_h.csv"), deg_h).unwrap();
    std::fs::write(dir.path().join("inc.csv"), inc).unwrap();
    let cases: [(&str, &[&str]); 2] = [
        ("deg_h.csv", &["--units", "deg/h"]),
        (
            "inc.csv",
            &["--units", "arcsec", "--columns", "a,b,c", "--rate-hz", "50"],
        ),
    ];
    for (name, extra) in cases {
        let out = dir.path().join(format!("out-{name}"));
        let rec = dir.path().join(name);
        let mut args = vec![os("--input"), rec.as_os_str(), os("--out"), out.as_os_str()];
        args.extend(extra.iter().map(|s| os(s)));
        let run = allan(&args);
        assert!(
            run.status.success(),
            "{name}: {}",
            String::from_utf8_lossy(&run.stderr)
        );
        let rows = fogcal::store::tables::read_allan(&out.join("allan.parquet")).unwrap();
        assert_eq!(rows.len(), outs[0].len());
        for (r, s) in rows.iter().zip(&outs[0]) {
            for i in 0..3 {
                let rel = r.adev_rad_s[i] / s.adev_rad_s[i] - 1.0;
                assert!(rel.abs() < 1e-9, "{name} tau {}: {rel:e}", r.tau_s);
                assert!(
                    (r.fit_rad_s[5][i] / s.fit_rad_s[5][i] - 1.0).abs() < 1e-5,
                    "{name} fit tau {}",
                    r.tau_s
                );
            }
        }
    }
}

/// Issue 19: the deterministic part. A rate ramp added to white noise shows as a fitted rate
/// ramp (with the mean removed only); `--detrend` removes and reports the trend, and the ramp is
/// then not fitted.
#[test]
fn issue19_a_linear_trend_is_a_rate_ramp_or_removed() {
    use rand::SeedableRng;
    use rand_distr::{Distribution, StandardNormal};
    let dir = tempfile::tempdir().unwrap();
    // 100 Hz, 2000 s: white noise N = 1e-6 rad/sqrt(s), an offset and a ramp R = 1e-9 rad/s^2
    // (above the white noise from tau = 130 s on).
    let (n, slope, offset) = (200_000, 1e-9, 2e-5);
    let mut rng = rand_xoshiro::Xoshiro256PlusPlus::seed_from_u64(19);
    let mut text = String::from("t_s,gx_rad_s,gy_rad_s,gz_rad_s\n");
    let mut sum = 0.0;
    for k in 0..n {
        let t = k as f64 * 0.01;
        let w: [f64; 3] = std::array::from_fn(|_| {
            let z: f64 = StandardNormal.sample(&mut rng);
            1e-5 * z
        });
        let x = w[0] + offset + slope * t;
        sum += x;
        text += &format!("{t:e},{x:e},{:e},{:e}\n", w[1], w[2]);
    }
    let rec = dir.path().join("ramp.csv");
    std::fs::write(&rec, text).unwrap();
    let plain = dir.path().join("plain");
    let run = allan(&[
        os("--input"),
        rec.as_os_str(),
        os("--json"),
        os("--out"),
        plain.as_os_str(),
    ]);
    assert!(
        run.status.success(),
        "{}",
        String::from_utf8_lossy(&run.stderr)
    );
    let j: serde_json::Value = serde_json::from_slice(&run.stdout).unwrap();
    let ramp = &j["axes"][0]["rate_ramp_deg_per_h2"];
    assert_eq!(ramp["resolved"], true, "{ramp}");
    let r_deg_h2 = fogcal::model::units::rad_per_s_to_deg_per_h(slope) * 3600.0;
    let (lo, hi) = (ramp["lo"].as_f64().unwrap(), ramp["hi"].as_f64().unwrap());
    assert!(
        (ramp["value"].as_f64().unwrap() - r_deg_h2).abs() < 1.5 * (hi - lo),
        "{ramp} vs {r_deg_h2}"
    );
    assert_eq!(j["axes"][1]["rate_ramp_deg_per_h2"]["resolved"], false);
    assert!(j["removed"]["trend_rad_s2"].is_null());
    let detrended = dir.path().join("detrended");
    let run = allan(&[
        os("--input"),
        rec.as_os_str(),
        os("--detrend"),
        os("--json"),
        os("--out"),
        detrended.as_os_str(),
    ]);
    let j: serde_json::Value = serde_json::from_slice(&run.stdout).unwrap();
    let trend = j["removed"]["trend_rad_s2"][0].as_f64().unwrap();
    // The least-squares slope of white noise of 1e-5 over 2000 s is known to 1e-5 / (n^0.5 577 s).
    assert!(
        (trend - slope).abs() < 4.0 * 1e-5 / (200_000f64.sqrt() * 577.0),
        "{trend}"
    );
    let mean = j["removed"]["mean_rad_s"][0].as_f64().unwrap();
    assert!((mean / (sum / n as f64) - 1.0).abs() < 1e-9, "{mean}");
    let ramp = &j["axes"][0]["rate_ramp_deg_per_h2"];
    assert_eq!(ramp["resolved"], false);
    assert!(
        ramp["note"]
            .as_str()
            .unwrap()
            .contains("linear trend was removed"),
        "{ramp}"
    );
    // Without the ramp the white noise alone is left, as on the other axes.
    let n_x = j["axes"][0]["arw_deg_sqrt_h"]["value"].as_f64().unwrap();
    let n_y = j["axes"][1]["arw_deg_sqrt_h"]["value"].as_f64().unwrap();
    assert!((n_x / n_y - 1.0).abs() < 0.02, "{n_x} {n_y}");
}

/// Issue 19, memory: a record of 1e8 samples per axis (here generated by `allan CONFIG
/// --record`, 2.8 GB of Parquet) is analysed by `--input` in bounded memory: the process's peak
/// resident set stays below 400 MiB. Prints the times and the peak. Needs 3.5 GB of disk; run
/// with `cargo nextest run --release --run-ignored only -E 'test(issue19_memory)'`.
#[test]
#[ignore = "writes a 2.8 GB record: run explicitly"]
fn issue19_memory_of_a_1e8_sample_record_is_bounded() {
    let dir = tempfile::tempdir_in(env!("CARGO_TARGET_TMPDIR")).unwrap();
    let cfg = config(
        &dir,
        "sigma_rad_s = [1e-6]\nbias_instability = { sigma_deg_per_h = 0.01, tau_s = 100 }\nrrw_deg_per_h_sqrt_h = 0.01",
    );
    let rec = dir.path().join("big.parquet");
    let peak = |stderr: &[u8]| -> (f64, f64) {
        let s = String::from_utf8_lossy(stderr);
        let line = s
            .lines()
            .find(|l| l.contains("peak resident memory"))
            .unwrap_or_else(|| panic!("{s}"));
        let secs: f64 = line
            .split(" in ")
            .nth(1)
            .unwrap()
            .split(' ')
            .next()
            .unwrap()
            .parse()
            .unwrap();
        let mib: f64 = line
            .rsplit("memory ")
            .next()
            .unwrap()
            .trim_end_matches(" MiB")
            .parse()
            .unwrap();
        (secs, mib)
    };
    let t = std::time::Instant::now();
    let sim = fogcal()
        .arg("allan")
        .arg(&cfg)
        .args(["--duration-s", "2000000", "--out"])
        .arg(dir.path().join("sim"))
        .arg("--record")
        .arg(&rec)
        .output()
        .unwrap();
    assert!(
        sim.status.success(),
        "{}",
        String::from_utf8_lossy(&sim.stderr)
    );
    let (_, sim_mib) = peak(&sim.stderr);
    let sim_s = t.elapsed().as_secs_f64();
    let size = std::fs::metadata(&rec).unwrap().len();
    let run = allan(&[
        os("--input"),
        rec.as_os_str(),
        os("--out"),
        dir.path().join("in").as_os_str(),
    ]);
    assert!(
        run.status.success(),
        "{}",
        String::from_utf8_lossy(&run.stderr)
    );
    let (secs, mib) = peak(&run.stderr);
    eprintln!(
        "1e8 samples per axis: simulated and written ({:.2} GB) in {sim_s:.0} s, peak {sim_mib:.0} MiB; --input analysed in {secs:.0} s, peak {mib:.0} MiB",
        size as f64 / 1e9
    );
    assert!(mib < 400.0 && sim_mib < 400.0, "{mib} MiB, {sim_mib} MiB");
    let rows =
        fogcal::store::tables::read_allan(&dir.path().join("in").join("allan.parquet")).unwrap();
    // The clusters reach beyond a third of the record (m <= (N - 1)/2 = 5e7; on the grid of 10
    // averaging times per decade the last is 39 813 120).
    let last_m = rows.last().unwrap().m;
    assert!(
        rows.iter().any(|r| r.stride > 1) && last_m > 100_000_000 / 3,
        "last m {last_m}"
    );
}
