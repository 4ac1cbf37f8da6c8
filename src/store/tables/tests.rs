//! Tests of the tables: round trips, merge, summary against a plain-Rust reference, corrupt
//! files. (Atomic writing is tested in `atomic.rs`.)

use std::path::{Path, PathBuf};

use polars::prelude::*;

use super::*;
use crate::model::calibration::Solver;
use crate::model::coefficients::Quantity;
use crate::model::names::Named;
use crate::model::spec::Method;

/// A small deterministic generator (the tests must not depend on the crate's RNG choices).
struct Lcg(u64);

impl Lcg {
    fn next_u64(&mut self) -> u64 {
        self.0 = self
            .0
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        self.0 >> 11
    }
    /// Uniform in [0, 1).
    fn f64(&mut self) -> f64 {
        (self.next_u64() >> 11) as f64 / (1u64 << 42) as f64
    }
    fn below(&mut self, n: u64) -> u64 {
        self.next_u64() % n
    }
}

fn run_rows(n: usize, rng: &mut Lcg) -> Vec<RunRow> {
    (0..n)
        .map(|_| {
            let si = rng.below(12) as u32;
            RunRow {
                sigma_index: si,
                sigma_rad_s: 1e-7 * f64::from(si + 1),
                arw_rad_sqrt_s: 1e-8 * f64::from(si + 1),
                seed: rng.below(5) as u32,
                pass: rng.below(3) as u32,
                orientation: 1 + rng.below(6) as u32,
                method: if rng.below(2) == 0 {
                    Method::Paper
                } else {
                    Method::Traditional
                },
                drift_n_rad_s: rng.f64() - 0.5,
                drift_up_rad_s: 1e-9 * (rng.f64() - 0.5),
                drift_e_rad_s: -rng.f64(),
                s_d: rng.f64(),
                fit_rms_dv_e_m_s: Some(rng.f64() * 1e-3),
                fit_rms_att_n_rad: Some(rng.f64() * 1e-9),
                fit_rms_dv_n_m_s: Some(rng.f64() * 1e-3),
                fit_rms_att_e_rad: None,
                fit_rms_dr_n_m: Some(rng.f64()),
                fit_rms_dr_e_m: Some(rng.f64()),
                fit_rms_att_up_rad: None,
                axes: Vec::new(),
            }
        })
        .collect()
}

/// Key of an estimate row: (sigma_index, seed, pass, method, solver, quantity).
type EstKey = (u32, u32, u32, Method, Solver, Quantity);

fn estimate_row(key: EstKey, truth: f64, estimate: f64) -> EstimateRow {
    let (si, seed, pass, method, solver, quantity) = key;
    let abs_error = (estimate - truth).abs();
    EstimateRow {
        sigma_index: si,
        sigma_rad_s: 1e-7 * f64::from(si + 1),
        arw_rad_sqrt_s: 1e-8 * f64::from(si + 1),
        seed,
        pass,
        method,
        solver,
        quantity,
        truth,
        estimate,
        abs_error,
        rel_error: (truth != 0.0).then(|| abs_error / truth.abs()),
        filter_std: None,
        axes: Vec::new(),
    }
}

/// Several groups of several seeds, plus the corner cases of the summary: a group with one null
/// `rel_error` among values, a group of a single row, a group whose `rel_error` is all null.
fn estimate_rows(rng: &mut Lcg) -> Vec<EstimateRow> {
    let mut rows = Vec::new();
    // sigma_index 2 and 10: sorted numerically, not as text.
    for si in [10u32, 2, 0] {
        for pass in [1u32, 0] {
            for method in [Method::Traditional, Method::Paper] {
                // D_xy sorts before dk_x in the tables (by spelling), after it in the model.
                for (qi, &quantity) in [Quantity::DkX, Quantity::WnY, Quantity::DXy]
                    .iter()
                    .enumerate()
                {
                    let truth = [1.5e-4, -3.0e-6, 2.0e-3][qi];
                    for seed in 0..(3 + rng.below(9) as u32) {
                        let est = truth * (1.0 + 0.1 * (rng.f64() - 0.5)) + 1e-7 * rng.f64();
                        rows.push(estimate_row(
                            (si, seed, pass, method, Solver::LeastSquares, quantity),
                            truth,
                            est,
                        ));
                    }
                }
            }
        }
    }
    // A group with one truth-0 row among others: the null is skipped (n = n_total - 1). Truth
    // is constant in real data; this only exercises the null handling.
    for seed in 0..6 {
        let truth = if seed == 3 { 0.0 } else { 0.25 };
        let est = truth + 0.01 * (rng.f64() - 0.3);
        rows.push(estimate_row(
            (
                2,
                seed,
                0,
                Method::Paper,
                Solver::LeastSquares,
                Quantity::DYz,
            ),
            truth,
            est,
        ));
    }
    // A group of a single row (std and sem null).
    rows.push(estimate_row(
        (2, 0, 0, Method::Paper, Solver::Vector, Quantity::DkX),
        1.5e-4,
        1.7e-4,
    ));
    // A group of two rows.
    rows.push(estimate_row(
        (2, 0, 0, Method::Paper, Solver::Vector, Quantity::WnY),
        1.0,
        1.2,
    ));
    rows.push(estimate_row(
        (2, 1, 0, Method::Paper, Solver::Vector, Quantity::WnY),
        1.0,
        0.7,
    ));
    // A group whose rel_error is all null (truth 0), abs_error defined.
    for seed in 0..4 {
        let est = 1e-6 * (rng.f64() - 0.5);
        rows.push(estimate_row(
            (
                10,
                seed,
                1,
                Method::Paper,
                Solver::LeastSquares,
                Quantity::WnZ,
            ),
            0.0,
            est,
        ));
    }
    // Shuffle (Fisher-Yates) so that groups are interleaved in the file.
    for i in (1..rows.len()).rev() {
        let j = rng.below(i as u64 + 1) as usize;
        rows.swap(i, j);
    }
    rows
}

/// The key of an estimate row as the files sort it: the enums by their spellings.
fn est_key(r: &EstimateRow) -> (u32, u32, u32, &'static str, &'static str, &'static str) {
    (
        r.sigma_index,
        r.seed,
        r.pass,
        r.method.name(),
        r.solver.name(),
        r.quantity.name(),
    )
}

fn run_key(r: &RunRow) -> (u32, u32, u32, u32, &'static str) {
    (
        r.sigma_index,
        r.seed,
        r.pass,
        r.orientation,
        r.method.name(),
    )
}

#[test]
fn runs_round_trip() {
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("runs.parquet");
    let rows = run_rows(257, &mut Lcg(1));
    write_runs(&p, &rows).unwrap();
    assert_eq!(read_runs(&p).unwrap(), rows);

    // An empty table keeps its schema.
    let e = dir.path().join("empty.runs.parquet");
    write_runs(&e, &[]).unwrap();
    assert_eq!(read_runs(&e).unwrap(), vec![]);
}

#[test]
fn estimates_round_trip_with_null_rel_error() {
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("estimates.parquet");
    let rows = estimate_rows(&mut Lcg(2));
    assert!(rows.iter().any(|r| r.rel_error.is_none()));
    write_estimates(&p, &rows).unwrap();
    assert_eq!(read_estimates(&p).unwrap(), rows);
    let e = dir.path().join("empty.estimates.parquet");
    write_estimates(&e, &[]).unwrap();
    assert_eq!(read_estimates(&e).unwrap(), vec![]);
}

#[test]
fn parquet_types_are_the_documented_ones() {
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("estimates.parquet");
    write_estimates(&p, &estimate_rows(&mut Lcg(3))).unwrap();
    let df = ParquetReader::new(std::fs::File::open(&p).unwrap())
        .finish()
        .unwrap();
    let s = df.schema();
    assert_eq!(s.get("sigma_index"), Some(&DataType::UInt32));
    assert_eq!(s.get("sigma_rad_s"), Some(&DataType::Float64));
    assert_eq!(s.get("method"), Some(&DataType::String));
    assert_eq!(s.get("rel_error"), Some(&DataType::Float64));
    assert!(df.column("rel_error").unwrap().null_count() > 0);
    let names: Vec<&str> = df.get_column_names().iter().map(|n| n.as_str()).collect();
    assert_eq!(
        names,
        [
            "sigma_index",
            "sigma_rad_s",
            "arw_rad_sqrt_s",
            "seed",
            "pass",
            "method",
            "solver",
            "quantity",
            "unit",
            "truth",
            "estimate",
            "abs_error",
            "rel_error",
            "filter_std"
        ]
    );
    // The filter's own std: Float64, null on the rows of the other methods (issue 17).
    assert_eq!(s.get("filter_std"), Some(&DataType::Float64));
    assert_eq!(
        df.column("filter_std").unwrap().null_count(),
        df.column("method")
            .unwrap()
            .str()
            .unwrap()
            .iter()
            .filter(|m| *m != Some("kalman"))
            .count()
    );
    // The unit of every row is its quantity's (issue 13).
    let quantity = df.column("quantity").unwrap().str().unwrap().clone();
    let unit = df.column("unit").unwrap().str().unwrap().clone();
    for i in 0..df.height() {
        let q = Quantity::from_name(quantity.get(i).unwrap()).unwrap();
        assert_eq!(unit.get(i), Some(q.unit().spelling()));
    }
}

#[test]
fn tables_without_the_unit_column_still_read() {
    // Tables of fogcal before issue 13 (the committed baseline of then) have no `unit`.
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("estimates.parquet");
    let rows = estimate_rows(&mut Lcg(3));
    write_estimates(&p, &rows).unwrap();
    let old = dir.path().join("old.parquet");
    write_without(&p, "unit", &old);
    assert_eq!(read_estimates(&old).unwrap(), rows);
}

/// Writes the table `from` without its column `column` to `to`, as fogcal wrote it before the
/// column existed.
fn write_without(from: &Path, column: &str, to: &Path) {
    let mut df = ParquetReader::new(std::fs::File::open(from).unwrap())
        .finish()
        .unwrap()
        .drop(column)
        .unwrap();
    super::frame::write_frame(to, &mut df).unwrap();
}

#[test]
fn writers_reject_non_finite_values() {
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("runs.parquet");
    let mut rows = run_rows(5, &mut Lcg(4));
    rows[3].s_d = f64::NAN;
    let e = write_runs(&p, &rows).unwrap_err();
    assert!(
        matches!(&e, TableError::NonFinite { column, row: 3, .. } if column == "s_d"),
        "{e}"
    );
    assert!(!p.exists());

    let q = dir.path().join("estimates.parquet");
    let mut est = estimate_rows(&mut Lcg(5));
    est[0].rel_error = Some(f64::INFINITY);
    let e = write_estimates(&q, &est).unwrap_err();
    assert!(matches!(&e, TableError::NonFinite { column, .. } if column == "rel_error"));
    assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 0);
}

/// Issue 18: a unit's rows are checked finite without a polars frame; the check must find what
/// the frame's check finds (same column, row and value, the first in the frame's order) and
/// cover every Float64 column of both tables, sweep axes included.
#[test]
fn the_rows_check_finds_what_the_frames_check_finds() {
    let p = Path::new("unit.parquet");
    let axis = |x: f64| {
        vec![(
            "axis_latitude_deg".to_string(),
            crate::config::AxisValue::Number(x),
        )]
    };
    let frame_floats = |df: &DataFrame| -> Vec<String> {
        df.columns()
            .iter()
            .filter(|c| c.dtype() == &DataType::Float64 && !c.name().starts_with("axis_"))
            .map(|c| c.name().to_string())
            .collect()
    };
    let names =
        |f: &frame::FloatColumns<RunRow>| f.iter().map(|(n, _)| n.to_string()).collect::<Vec<_>>();
    let runs = run_rows(4, &mut Lcg(7));
    let df = runs::runs_frame(p, &runs).unwrap();
    assert_eq!(names(runs::RUNS_FLOATS), frame_floats(&df));
    let est = estimate_rows(&mut Lcg(8));
    let df = estimates::estimates_frame(p, &est).unwrap();
    let est_names: Vec<String> = estimates::ESTIMATES_FLOATS
        .iter()
        .map(|(n, _)| n.to_string())
        .collect();
    assert_eq!(est_names, frame_floats(&df));

    let same = |runs: &[RunRow]| {
        let by_rows = frame::check_rows_finite(p, runs, runs::RUNS_FLOATS, |r| &r.axes);
        let by_frame = frame::check_finite(p, &runs::runs_frame(p, runs).unwrap());
        assert_eq!(format!("{by_rows:?}"), format!("{by_frame:?}"));
        by_rows
    };
    let mut rows = run_rows(4, &mut Lcg(7));
    rows.iter_mut().for_each(|r| r.axes = axis(58.0));
    assert!(same(&rows).is_ok());
    // Two bad values: the frame's column order decides which is reported.
    rows[3].drift_n_rad_s = f64::NAN;
    rows[1].fit_rms_dr_e_m = Some(f64::NEG_INFINITY);
    assert!(matches!(
        same(&rows),
        Err(TableError::NonFinite { row: 3, .. })
    ));
    rows[3].drift_n_rad_s = 0.0;
    assert!(matches!(
        same(&rows),
        Err(TableError::NonFinite { row: 1, .. })
    ));
    rows[1].fit_rms_dr_e_m = None;
    rows[2].axes = axis(f64::INFINITY);
    assert!(
        matches!(same(&rows), Err(TableError::NonFinite { row: 2, ref column, .. }) if column == "axis_latitude_deg")
    );

    let mut est = estimate_rows(&mut Lcg(8));
    est[5].filter_std = Some(f64::NAN);
    est[6].abs_error = f64::INFINITY;
    let by_rows = frame::check_rows_finite(p, &est, estimates::ESTIMATES_FLOATS, |r| &r.axes);
    let by_frame = frame::check_finite(p, &estimates::estimates_frame(p, &est).unwrap());
    assert_eq!(format!("{by_rows:?}"), format!("{by_frame:?}"));
    assert!(matches!(by_rows, Err(TableError::NonFinite { row: 6, .. })));
}

/// Issue 18: the bytes of a merged table depend on its rows alone, not on how they were split
/// into partial files (checkpoint batches and shards differ from run to run): 300 000 rows (more
/// than one row group) merged from one file and from 7 files of uneven sizes.
#[test]
fn merged_bytes_do_not_depend_on_the_split_into_files() {
    let dir = tempfile::tempdir().unwrap();
    let mut rng = Lcg(18);
    let one = run_rows(1000, &mut rng);
    let rows: Vec<RunRow> = (0..300)
        .flat_map(|k| {
            one.iter().map(move |r| RunRow {
                seed: k,
                ..r.clone()
            })
        })
        .collect();
    let whole = dir.path().join("whole.parquet");
    write_runs(&whole, &rows).unwrap();
    let mut parts = Vec::new();
    let mut start = 0;
    for (i, len) in [1usize, 70_000, 3, 100_000, 29_996, 60_000, 40_000]
        .into_iter()
        .enumerate()
    {
        let p = dir.path().join(format!("part-{i}.parquet"));
        write_runs(&p, &rows[start..start + len]).unwrap();
        parts.push(p);
        start += len;
    }
    assert_eq!(start, rows.len());
    let (a, b) = (dir.path().join("a.parquet"), dir.path().join("b.parquet"));
    merge_parquet(&[whole], &a, &[]).unwrap();
    merge_parquet(&parts, &b, &[]).unwrap();
    assert_eq!(read_runs(&b).unwrap().len(), rows.len());
    assert!(
        std::fs::read(&a).unwrap() == std::fs::read(&b).unwrap(),
        "the bytes differ"
    );
}

/// Splits rows into `k` partial files in a scrambled way, merges them, and compares with the
/// concatenation sorted (stably) by the keys.
#[test]
fn merge_equals_sorted_concatenation() {
    let dir = tempfile::tempdir().unwrap();
    let ck = dir.path().join("checkpoints");
    std::fs::create_dir(&ck).unwrap();
    let mut rng = Lcg(6);

    let est = estimate_rows(&mut rng);
    let runs = run_rows(500, &mut rng);
    let k = 5;
    let mut est_parts = Vec::new();
    let mut run_parts = Vec::new();
    let mut est_concat = Vec::new();
    let mut run_concat = Vec::new();
    for u in 0..k {
        let e: Vec<EstimateRow> = est
            .iter()
            .enumerate()
            .filter(|(i, _)| i % k == u)
            .map(|(_, r)| r.clone())
            .collect();
        let r: Vec<RunRow> = runs
            .iter()
            .enumerate()
            .filter(|(i, _)| (i * 7 + 3) % k == u)
            .map(|(_, r)| r.clone())
            .collect();
        let ep = ck.join(format!("u-{u:05}-00012.estimates.parquet"));
        let rp = ck.join(format!("u-{u:05}-00012.runs.parquet"));
        write_estimates(&ep, &e).unwrap();
        write_runs(&rp, &r).unwrap();
        est_parts.push(ep);
        run_parts.push(rp);
        est_concat.extend(e);
        run_concat.extend(r);
    }
    // An empty partial file is fine too.
    let empty = ck.join("u-99999-00000.runs.parquet");
    write_runs(&empty, &[]).unwrap();
    run_parts.push(empty);

    let est_out = dir.path().join("estimates.parquet");
    merge_parquet(&est_parts, &est_out, ESTIMATES_KEY).unwrap();
    est_concat.sort_by_key(est_key);
    assert_eq!(read_estimates(&est_out).unwrap(), est_concat);

    let run_out = dir.path().join("runs.parquet");
    merge_parquet(&run_parts, &run_out, RUNS_KEY).unwrap();
    run_concat.sort_by_key(run_key);
    assert_eq!(read_runs(&run_out).unwrap(), run_concat);

    // Without sort keys: plain concatenation in input order.
    let cat = dir.path().join("cat.parquet");
    merge_parquet(&run_parts, &cat, &[]).unwrap();
    let plain: Vec<RunRow> = run_parts
        .iter()
        .flat_map(|p| read_runs(p).unwrap())
        .collect();
    assert_eq!(read_runs(&cat).unwrap(), plain);

    // Equal keys keep the input order (stable), here sorting by one key only.
    let by_pass = dir.path().join("by_pass.parquet");
    merge_parquet(&run_parts, &by_pass, &["pass"]).unwrap();
    let mut stable = plain.clone();
    stable.sort_by_key(|r| r.pass);
    assert_eq!(read_runs(&by_pass).unwrap(), stable);

    // The output may be one of the inputs; nothing but the outputs is left in the directory.
    merge_parquet(&run_parts[..2], &run_parts[0], RUNS_KEY).unwrap();
    let mut entries: Vec<String> = std::fs::read_dir(dir.path())
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    entries.sort();
    assert_eq!(
        entries,
        [
            "by_pass.parquet",
            "cat.parquet",
            "checkpoints",
            "estimates.parquet",
            "runs.parquet"
        ]
    );
    assert_eq!(std::fs::read_dir(&ck).unwrap().count(), 2 * k + 1);
}

#[test]
fn merge_errors_name_the_file() {
    let dir = tempfile::tempdir().unwrap();
    let a = dir.path().join("a.runs.parquet");
    let b = dir.path().join("b.estimates.parquet");
    write_runs(&a, &run_rows(10, &mut Lcg(7))).unwrap();
    write_estimates(&b, &estimate_rows(&mut Lcg(8))).unwrap();
    let out = dir.path().join("out.parquet");

    let e = merge_parquet(&[a.clone(), b.clone()], &out, RUNS_KEY).unwrap_err();
    assert!(
        matches!(&e, TableError::SchemaMismatch { path, .. } if *path == b),
        "{e}"
    );
    assert!(e.to_string().contains("b.estimates.parquet"), "{e}");

    let e = merge_parquet(std::slice::from_ref(&a), &out, &["no_such"]).unwrap_err();
    assert!(matches!(&e, TableError::UnknownSortKey { .. }), "{e}");

    let e = merge_parquet(&[], &out, RUNS_KEY).unwrap_err();
    assert!(matches!(&e, TableError::NoInputs { .. }), "{e}");

    let missing = dir.path().join("missing.parquet");
    let e = merge_parquet(&[a.clone(), missing], &out, RUNS_KEY).unwrap_err();
    assert!(matches!(&e, TableError::Io { .. }), "{e}");

    let bad = dir.path().join("bad.parquet");
    let bytes = std::fs::read(&a).unwrap();
    std::fs::write(&bad, &bytes[..bytes.len() / 2]).unwrap();
    let e = merge_parquet(&[a.clone(), bad.clone()], &out, RUNS_KEY).unwrap_err();
    assert!(e.to_string().contains("bad.parquet"), "{e}");
    assert!(!out.exists());
}

// ---------------------------------------------------------------------------------------------
// Summary against a plain-Rust reference.

fn mean(x: &[f64]) -> Option<f64> {
    (!x.is_empty()).then(|| x.iter().sum::<f64>() / x.len() as f64)
}

fn std1(x: &[f64]) -> Option<f64> {
    if x.len() < 2 {
        return None;
    }
    let m = mean(x)?;
    let ss: f64 = x.iter().map(|v| (v - m) * (v - m)).sum();
    Some((ss / (x.len() - 1) as f64).sqrt())
}

/// numpy's default ("linear") quantile.
fn quantile(x: &[f64], q: f64) -> Option<f64> {
    if x.is_empty() {
        return None;
    }
    let mut s = x.to_vec();
    s.sort_by(f64::total_cmp);
    let h = (s.len() - 1) as f64 * q;
    let lo = h.floor() as usize;
    let hi = h.ceil() as usize;
    Some(s[lo] + (h - lo as f64) * (s[hi] - s[lo]))
}

fn reference_stats(x: &[f64]) -> [Option<f64>; 9] {
    let std = std1(x);
    [
        mean(x),
        std,
        std.map(|s| s / (x.len() as f64).sqrt()),
        mean(&x.iter().map(|v| v * v).collect::<Vec<_>>()).map(f64::sqrt),
        quantile(x, 0.0),
        quantile(x, 0.05),
        quantile(x, 0.5),
        quantile(x, 0.95),
        quantile(x, 1.0),
    ]
}

fn close(a: Option<f64>, b: Option<f64>) -> bool {
    match (a, b) {
        (None, None) => true,
        (Some(a), Some(b)) => a == b || (a - b).abs() <= 1e-12 * a.abs().max(b.abs()),
        _ => false,
    }
}

type GroupKey = (u32, u32, &'static str, &'static str, Quantity);

fn row_stats(r: &SummaryRow) -> [[Option<f64>; 9]; 2] {
    [
        [
            r.rel_error_mean,
            r.rel_error_std,
            r.rel_error_sem,
            r.rel_error_rms,
            r.rel_error_min,
            r.rel_error_p05,
            r.rel_error_median,
            r.rel_error_p95,
            r.rel_error_max,
        ],
        [
            r.abs_error_mean,
            r.abs_error_std,
            r.abs_error_sem,
            r.abs_error_rms,
            r.abs_error_min,
            r.abs_error_p05,
            r.abs_error_median,
            r.abs_error_p95,
            r.abs_error_max,
        ],
    ]
}

#[test]
fn summary_matches_plain_rust() {
    let dir = tempfile::tempdir().unwrap();
    let est_path = dir.path().join("estimates.parquet");
    let sum_path = dir.path().join("summary.parquet");
    let rows = estimate_rows(&mut Lcg(9));
    write_estimates(&est_path, &rows).unwrap();
    write_summary(&est_path, &sum_path).unwrap();
    let summary = read_summary(&sum_path).unwrap();

    // Reference: group in plain Rust (BTreeMap sorts by key: sigma_index numerically, then
    // pass, then the strings of method and solver, then the quantities in the model's order;
    // sigma_rad_s and arw are functions of sigma_index here).
    let mut groups: std::collections::BTreeMap<GroupKey, Vec<&EstimateRow>> = Default::default();
    for r in &rows {
        groups
            .entry((
                r.sigma_index,
                r.pass,
                r.method.name(),
                r.solver.name(),
                r.quantity,
            ))
            .or_default()
            .push(r);
    }
    assert_eq!(summary.len(), groups.len());
    let mut saw = [false; 4]; // null among values, single row, all null, n = 2
    for (s, (key, g)) in summary.iter().zip(&groups) {
        assert_eq!(
            (
                s.sigma_index,
                s.pass,
                s.method.name(),
                s.solver.name(),
                s.quantity
            ),
            *key
        );
        assert_eq!(s.sigma_rad_s, g[0].sigma_rad_s);
        assert_eq!(s.arw_rad_sqrt_s, g[0].arw_rad_sqrt_s);
        assert_eq!(s.truth, g[0].truth, "truth is the group's first");
        let rel: Vec<f64> = g.iter().filter_map(|r| r.rel_error).collect();
        let abs: Vec<f64> = g.iter().map(|r| r.abs_error).collect();
        assert_eq!(s.n as usize, rel.len());
        assert_eq!(s.n_total as usize, g.len());
        saw[0] |= !rel.is_empty() && rel.len() < g.len();
        saw[1] |= g.len() == 1;
        saw[2] |= rel.is_empty();
        saw[3] |= g.len() == 2;
        let got = row_stats(s);
        for (ci, x) in [rel, abs].iter().enumerate() {
            let want = reference_stats(x);
            for si in 0..9 {
                assert!(
                    close(got[ci][si], want[si]),
                    "group {key:?} column {ci} stat {si}: polars {:?}, reference {:?}",
                    got[ci][si],
                    want[si]
                );
            }
        }
        if g.len() == 1 {
            assert_eq!(s.abs_error_std, None);
            assert_eq!(s.abs_error_sem, None);
            assert!(s.abs_error_mean.is_some());
        }
        if s.n == 0 {
            assert!(got[0].iter().all(Option::is_none));
            assert!(got[1].iter().all(Option::is_some));
        }
    }
    assert_eq!(saw, [true; 4]);

    // The summary file has the documented types, nulls and no NaN anywhere.
    let df = ParquetReader::new(std::fs::File::open(&sum_path).unwrap())
        .finish()
        .unwrap();
    assert_eq!(df.schema().get("n"), Some(&DataType::UInt32));
    assert_eq!(df.schema().get("n_total"), Some(&DataType::UInt32));
    assert_eq!(df.schema().get("rel_error_p95"), Some(&DataType::Float64));
    for c in df.columns() {
        if let Ok(ca) = c.f64() {
            assert!(ca.iter().flatten().all(f64::is_finite), "{}", c.name());
        }
    }
    assert!(df.column("rel_error_std").unwrap().null_count() >= 2);
}

/// The summary's `filter_std_mean`: the mean of the group's `filter_std` for the Kalman filter's
/// rows, null for the other methods' and for estimates written before the column existed.
#[test]
fn summary_has_the_mean_filter_std_of_the_kalman_rows() {
    let dir = tempfile::tempdir().unwrap();
    let stds = [2.5e-6, 3.0e-6, 4.25e-6];
    let mut rows = Vec::new();
    for (seed, &std) in (0u32..).zip(&stds) {
        let kalman = (0, seed, 0, Method::Kalman, Solver::Filter, Quantity::DkX);
        rows.push(EstimateRow {
            filter_std: Some(std),
            ..estimate_row(kalman, 3e-5, 3e-5 + 1e-6 * f64::from(seed))
        });
        let paper = (0, seed, 0, Method::Paper, Solver::ClosedForm, Quantity::DkX);
        rows.push(estimate_row(paper, 3e-5, 3.1e-5));
    }
    let est = dir.path().join("estimates.parquet");
    write_estimates(&est, &rows).unwrap();
    let summary_of = |est: &Path, name: &str| {
        let out = dir.path().join(name);
        write_summary(est, &out).unwrap();
        read_summary(&out).unwrap()
    };
    let summary = summary_of(&est, "summary.parquet");
    let of = |s: &[SummaryRow], m: Method| s.iter().find(|r| r.method == m).unwrap().clone();
    let want = stds.iter().sum::<f64>() / 3.0;
    let got = of(&summary, Method::Kalman).filter_std_mean.unwrap();
    assert!((got - want).abs() <= 1e-15 * want, "{got} vs {want}");
    assert_eq!(of(&summary, Method::Paper).filter_std_mean, None);

    // Estimates of fogcal before issue 17 have no `filter_std`: every mean is null.
    let old = dir.path().join("old-estimates.parquet");
    write_without(&est, "filter_std", &old);
    let old_summary = summary_of(&old, "old-summary.parquet");
    assert!(old_summary.iter().all(|r| r.filter_std_mean.is_none()));
    assert_eq!(
        of(&old_summary, Method::Kalman).abs_error_mean,
        of(&summary, Method::Kalman).abs_error_mean
    );

    // A summary written before the column reads with it null.
    let before = dir.path().join("summary-before.parquet");
    write_without(
        &dir.path().join("summary.parquet"),
        "filter_std_mean",
        &before,
    );
    let read = read_summary(&before).unwrap();
    assert_eq!(of(&read, Method::Kalman).filter_std_mean, None);
    assert_eq!(read.len(), summary.len());
}

#[test]
fn summary_of_foreign_nan_is_an_error() {
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("estimates.parquet");
    let mut df = df!(
        "sigma_index" => [0u32, 0],
        "sigma_rad_s" => [1e-7, 1e-7],
        "arw_rad_sqrt_s" => [1e-8, 1e-8],
        "seed" => [0u32, 1],
        "pass" => [0u32, 0],
        "method" => ["paper", "paper"],
        "solver" => ["least-squares", "least-squares"],
        "quantity" => ["dk_x", "dk_x"],
        "truth" => [1.0, 1.0],
        "estimate" => [1.0, f64::NAN],
        "abs_error" => [0.0, f64::NAN],
        "rel_error" => [Some(0.0), None::<f64>],
    )
    .unwrap();
    ParquetWriter::new(std::fs::File::create(&p).unwrap())
        .finish(&mut df)
        .unwrap();
    assert!(matches!(
        read_estimates(&p),
        Err(TableError::NonFinite { row: 1, .. })
    ));
    let out = dir.path().join("summary.parquet");
    let e = write_summary(&p, &out).unwrap_err();
    assert!(
        matches!(&e, TableError::NonFiniteStatistic { statistic, .. } if statistic.starts_with("abs_error")),
        "{e}"
    );
    assert!(!out.exists());
}

#[test]
fn summary_of_empty_estimates_is_empty() {
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("estimates.parquet");
    write_estimates(&p, &[]).unwrap();
    let out = dir.path().join("summary.parquet");
    write_summary(&p, &out).unwrap();
    assert_eq!(read_summary(&out).unwrap(), vec![]);
}

// ---------------------------------------------------------------------------------------------
// Bad input files.

fn write_foreign(path: &Path, mut df: DataFrame) {
    ParquetWriter::new(std::fs::File::create(path).unwrap())
        .finish(&mut df)
        .unwrap();
}

#[test]
fn schema_errors_name_file_and_column() {
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("runs.parquet");
    write_foreign(
        &p,
        df!("sigma_index" => [0i64], "sigma_rad_s" => [1.0]).unwrap(),
    );
    let e = read_runs(&p).unwrap_err();
    assert!(
        matches!(&e, TableError::WrongType { column, .. } if column == "sigma_index"),
        "{e}"
    );
    let msg = e.to_string();
    assert!(
        msg.contains("runs.parquet") && msg.contains("sigma_index") && msg.contains("Int64"),
        "{msg}"
    );

    write_foreign(
        &p,
        df!("sigma_index" => [0u32], "sigma_rad_s" => [1.0]).unwrap(),
    );
    let e = read_runs(&p).unwrap_err();
    assert!(
        matches!(&e, TableError::MissingColumn { column, .. } if column == "arw_rad_sqrt_s"),
        "{e}"
    );
    assert!(e.to_string().contains("runs.parquet"));
    let out = dir.path().join("summary.parquet");
    assert!(matches!(
        write_summary(&p, &out),
        Err(TableError::MissingColumn { .. })
    ));

    // A null in a non-nullable column.
    let mut rows = run_rows(3, &mut Lcg(10));
    rows.truncate(2);
    let q = dir.path().join("nulls.parquet");
    write_runs(&q, &rows).unwrap();
    let mut df = ParquetReader::new(std::fs::File::open(&q).unwrap())
        .finish()
        .unwrap();
    df.with_column(Column::new("seed".into(), [Some(1u32), None]))
        .unwrap();
    write_foreign(&q, df);
    let e = read_runs(&q).unwrap_err();
    assert!(
        matches!(&e, TableError::UnexpectedNull { column, row: 1, .. } if column == "seed"),
        "{e}"
    );
}

/// Rewrites the file at `path` with `value` in row 1 of the string column `column`.
fn replace_in_row_1(path: &Path, column: &str, value: &str) {
    let mut df = ParquetReader::new(std::fs::File::open(path).unwrap())
        .finish()
        .unwrap();
    let mut values: Vec<String> = df
        .column(column)
        .unwrap()
        .str()
        .unwrap()
        .iter()
        .map(|v| v.unwrap().to_string())
        .collect();
    values[1] = value.to_string();
    df.with_column(Column::new(column.into(), values)).unwrap();
    write_foreign(path, df);
}

#[test]
fn an_unknown_method_solver_or_quantity_names_file_column_and_value() {
    let dir = tempfile::tempdir().unwrap();
    let check = |e: TableError, column: &str, value: &str, known: &str| {
        assert!(
            matches!(&e, TableError::UnknownName { column: c, row: 1, value: v, .. } if *c == column && v == value),
            "{e}"
        );
        let msg = e.to_string();
        assert!(
            msg.contains(".parquet")
                && msg.contains(column)
                && msg.contains(value)
                && msg.contains(known),
            "{msg}"
        );
    };
    let runs = dir.path().join("runs.parquet");
    write_runs(&runs, &run_rows(3, &mut Lcg(12))).unwrap();
    replace_in_row_1(&runs, "method", "kalmann");
    check(
        read_runs(&runs).unwrap_err(),
        "method",
        "kalmann",
        "`traditional`",
    );

    let rows = estimate_rows(&mut Lcg(13));
    for (column, value, known) in [
        ("method", "kalmann", "`paper`"),
        ("solver", "newton", "`least-squares`"),
        ("quantity", "scale_x", "`dk_x`"),
    ] {
        let est = dir.path().join(format!("{column}.estimates.parquet"));
        write_estimates(&est, &rows).unwrap();
        replace_in_row_1(&est, column, value);
        check(read_estimates(&est).unwrap_err(), column, value, known);
        let sum = dir.path().join(format!("{column}.summary.parquet"));
        assert!(matches!(
            write_summary(&est, &sum),
            Err(TableError::UnknownName { .. })
        ));
        assert!(!sum.exists());
    }
    let sum = dir.path().join("summary.parquet");
    let est = dir.path().join("estimates.parquet");
    write_estimates(&est, &rows).unwrap();
    write_summary(&est, &sum).unwrap();
    replace_in_row_1(&sum, "quantity", "D_zz");
    check(
        read_summary(&sum).unwrap_err(),
        "quantity",
        "D_zz",
        "`v_zy`",
    );
}

fn assert_all_readers_fail(path: &Path, what: &str) {
    let out = path.with_extension("summary.parquet");
    assert!(read_runs(path).is_err(), "{what}: read_runs");
    assert!(read_estimates(path).is_err(), "{what}: read_estimates");
    assert!(read_summary(path).is_err(), "{what}: read_summary");
    assert!(write_summary(path, &out).is_err(), "{what}: write_summary");
    assert!(!out.exists());
    let merged = path.with_extension("merged.parquet");
    assert!(
        merge_parquet(&[path.to_path_buf()], &merged, ESTIMATES_KEY).is_err(),
        "{what}: merge"
    );
    assert!(!merged.exists());
}

#[test]
fn corrupt_files_are_errors_not_panics() {
    let dir = tempfile::tempdir().unwrap();
    let good = dir.path().join("good.parquet");
    write_estimates(&good, &estimate_rows(&mut Lcg(11))).unwrap();
    let bytes = std::fs::read(&good).unwrap();
    let n = bytes.len();

    let p: PathBuf = dir.path().join("bad.parquet");
    std::fs::write(&p, &bytes[..n / 2]).unwrap();
    assert_all_readers_fail(&p, "truncated to half");

    std::fs::write(&p, &bytes[..n - 1]).unwrap();
    assert_all_readers_fail(&p, "last byte cut");

    std::fs::write(&p, b"").unwrap();
    assert_all_readers_fail(&p, "empty");

    std::fs::write(&p, b"sigma_index,seed\n1,2\n").unwrap();
    assert_all_readers_fail(&p, "not parquet");

    // Flipped bytes in the footer (metadata just before the length and magic).
    let mut b = bytes.clone();
    for x in &mut b[n - 40..n - 8] {
        *x ^= 0xA5;
    }
    std::fs::write(&p, &b).unwrap();
    assert_all_readers_fail(&p, "footer flipped");

    // The footer length points outside the file.
    let mut b = bytes.clone();
    b[n - 6] ^= 0x7F;
    std::fs::write(&p, &b).unwrap();
    assert_all_readers_fail(&p, "footer length flipped");

    // Any single flipped bit, anywhere: Parquet pages have no checksum, but the content
    // checksum in the footer catches what decodes to other values. So a read either fails or
    // returns exactly the rows written (flips in statistics or padding change nothing).
    let rows = read_estimates(&good).unwrap();
    let good_summary_path = dir.path().join("good.summary.parquet");
    write_summary(&good, &good_summary_path).unwrap();
    let good_summary = read_summary(&good_summary_path).unwrap();
    let mut failed = 0;
    for start in (0..n).step_by(11) {
        let mut b = bytes.clone();
        b[start] ^= 0x10;
        std::fs::write(&p, &b).unwrap();
        match read_estimates(&p) {
            Ok(r) => assert_eq!(r, rows, "bit flip at byte {start} of {n} went unnoticed"),
            Err(_) => failed += 1,
        }
        // The summary (a lazy scan, checksum verified by streaming) likewise.
        if start % 77 == 0 {
            let s = dir.path().join("s.parquet");
            if write_summary(&p, &s).is_ok() {
                assert_eq!(read_summary(&s).unwrap(), good_summary, "flip at {start}");
            }
        }
    }
    assert!(failed > n / 11 / 2, "only {failed} flips detected");
}

#[test]
fn checksum_survives_merge_and_catches_changes() {
    let dir = tempfile::tempdir().unwrap();
    let rows = estimate_rows(&mut Lcg(12));
    let (a, b) = rows.split_at(rows.len() / 3);
    let pa = dir.path().join("a.parquet");
    let pb = dir.path().join("b.parquet");
    write_estimates(&pa, a).unwrap();
    write_estimates(&pb, b).unwrap();
    let out = dir.path().join("m.parquet");
    merge_parquet(&[pa.clone(), pb.clone()], &out, ESTIMATES_KEY).unwrap();
    let ca = frame::read_footer(&pa).unwrap().checksum.unwrap();
    let cb = frame::read_footer(&pb).unwrap().checksum.unwrap();
    let cm = frame::read_footer(&out).unwrap().checksum.unwrap();
    assert_eq!(cm, ca.wrapping_add(cb));
    assert_eq!(read_estimates(&out).unwrap().len(), rows.len());

    // Same content, other row order: same checksum. One value changed: another checksum.
    let mut shuffled = rows.clone();
    shuffled.reverse();
    let ps = dir.path().join("s.parquet");
    write_estimates(&ps, &shuffled).unwrap();
    assert_eq!(frame::read_footer(&ps).unwrap().checksum.unwrap(), cm);
    shuffled[5].estimate = f64::from_bits(shuffled[5].estimate.to_bits() ^ 1);
    write_estimates(&ps, &shuffled).unwrap();
    assert_ne!(frame::read_footer(&ps).unwrap().checksum.unwrap(), cm);

    // A file whose values were changed by another tool but kept the footer entry is caught.
    let mut df = ParquetReader::new(std::fs::File::open(&pa).unwrap())
        .finish()
        .unwrap();
    let est: Vec<f64> = df
        .column("estimate")
        .unwrap()
        .f64()
        .unwrap()
        .iter()
        .map(|v| v.unwrap() * 2.0)
        .collect();
    df.with_column(Column::new("estimate".into(), est)).unwrap();
    let pc = dir.path().join("c.parquet");
    ParquetWriter::new(std::fs::File::create(&pc).unwrap())
        .with_key_value_metadata(Some(frame::checksum_metadata(ca)))
        .finish(&mut df)
        .unwrap();
    let e = read_estimates(&pc).unwrap_err();
    assert!(matches!(e, TableError::ChecksumMismatch { .. }), "{e}");
    assert!(e.to_string().contains("c.parquet"));
    // ... and by the summary and the merge (which names the bad input).
    let e = write_summary(&pc, &dir.path().join("summary.parquet")).unwrap_err();
    assert!(matches!(e, TableError::ChecksumMismatch { .. }), "{e}");
    let out2 = dir.path().join("m2.parquet");
    let e = merge_parquet(&[pb.clone(), pc.clone()], &out2, ESTIMATES_KEY).unwrap_err();
    assert!(
        matches!(&e, TableError::ChecksumMismatch { path, .. } if *path == pc),
        "{e}"
    );
    assert!(!out2.exists());
    assert!(!dir.path().join("summary.parquet").exists());

    // A foreign file without the entry is read without verification.
    let pd = dir.path().join("d.parquet");
    ParquetWriter::new(std::fs::File::create(&pd).unwrap())
        .finish(&mut df)
        .unwrap();
    assert!(frame::read_footer(&pd).unwrap().checksum.is_none());
    assert_eq!(read_estimates(&pd).unwrap().len(), a.len());
}

#[test]
fn missing_file_is_an_io_error() {
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("nope.parquet");
    let e = read_runs(&p).unwrap_err();
    assert!(matches!(e, TableError::Io { .. }));
    assert!(e.to_string().contains("nope.parquet"));
}

/// Issues 7 and 14: the `axis_<name>` columns of a sweep with axes, of each value type
/// (Float64, Boolean, String), go through writing, reading, merging and the summary, which
/// groups by grid point and carries each group's axis values.
#[test]
fn axis_columns_round_trip_and_reach_the_summary() {
    use crate::config::AxisValue;
    let dir = tempfile::tempdir().unwrap();
    let mut rng = Lcg(11);
    let with_axes = |si: u32| {
        vec![
            (
                "axis_bi".to_string(),
                AxisValue::Number(0.001 * f64::from(si % 3)),
            ),
            ("axis_reset".to_string(), AxisValue::Bool(si >= 3)),
            (
                "axis_alignment".to_string(),
                AxisValue::Text(["reference", "sensors"][si as usize % 2].to_string()),
            ),
        ]
    };
    let mut rows = estimate_rows(&mut rng);
    for r in &mut rows {
        r.axes = with_axes(r.sigma_index);
    }
    let path = dir.path().join("e.parquet");
    write_estimates(&path, &rows).unwrap();
    assert_eq!(read_estimates(&path).unwrap(), rows);
    let footer = super::frame::read_footer(&path).unwrap();
    let dtype = |n: &str| footer.schema.get(n).cloned().unwrap();
    assert_eq!(dtype("axis_bi"), DataType::Float64);
    assert_eq!(dtype("axis_reset"), DataType::Boolean);
    assert_eq!(dtype("axis_alignment"), DataType::String);
    let merged = dir.path().join("m.parquet");
    merge_parquet(&[path.clone(), path.clone()], &merged, ESTIMATES_KEY).unwrap();
    assert!(
        read_estimates(&merged)
            .unwrap()
            .iter()
            .all(|r| r.axes == with_axes(r.sigma_index))
    );
    let summary = dir.path().join("s.parquet");
    write_summary(&path, &summary).unwrap();
    let s = read_summary(&summary).unwrap();
    assert!(!s.is_empty());
    for row in &s {
        assert_eq!(row.axes, with_axes(row.sigma_index), "{row:?}");
    }
    // The same groups as without the axis columns.
    let plain: Vec<_> = rows
        .iter()
        .cloned()
        .map(|mut r| {
            r.axes.clear();
            r
        })
        .collect();
    let (p, ps) = (dir.path().join("p.parquet"), dir.path().join("ps.parquet"));
    write_estimates(&p, &plain).unwrap();
    write_summary(&p, &ps).unwrap();
    let plain_summary: Vec<_> = read_summary(&ps).unwrap();
    assert_eq!(plain_summary.len(), s.len());
    for (a, b) in plain_summary.iter().zip(&s) {
        let mut b = b.clone();
        b.axes.clear();
        assert_eq!(a, &b);
    }
}

#[test]
fn a_table_written_from_pieces_is_its_rows_whatever_the_pieces() {
    // Beyond one row group (65 536 rows), cut into pieces that straddle its boundary.
    let rows = run_rows(70_003, &mut Lcg(17));
    let dir = tempfile::tempdir().unwrap();
    let written = |name: &str, piece: usize| {
        let path = dir.path().join(name);
        write_runs_from(&path, rows.chunks(piece).map(|c| Ok(c.to_vec()))).unwrap();
        std::fs::read(&path).unwrap()
    };
    let by_7 = written("by7.parquet", 7);
    assert_eq!(written("by13.parquet", 13_001), by_7);
    assert_eq!(read_runs(&dir.path().join("by7.parquet")).unwrap(), rows);
    // The first error among the pieces is the table's, and no file is left.
    let path = dir.path().join("failed.parquet");
    let pieces = [
        Ok(rows[..3].to_vec()),
        Err(TableError::NoInputs {
            output: PathBuf::from("piece 2"),
        }),
    ];
    let err = write_runs_from(&path, pieces).unwrap_err();
    assert!(err.to_string().contains("piece 2"), "{err}");
    assert!(!path.exists());
}
