//! Issue 6, load: the soak sweep (`sweeps/soak.toml`, at least 100 000 orientation runs at a
//! reduced duration) completes with flat memory and the statistics that white noise implies.
//!
//! A few minutes long, so ignored by the ordinary test command; `.ci/run` runs it with
//! `cargo nextest run --run-ignored only -E 'test(issue_6_soak)'`.

use std::collections::BTreeMap;
use std::path::Path;

use fogcal::config::Config;
use fogcal::model::calibration::Solver;
use fogcal::model::coefficients::Quantity;
use fogcal::model::experiment::Experiment;
use fogcal::model::spec::Method;
use fogcal::store::tables::{SummaryRow, read_summary};

use crate::support::{fogcal, manifest, tempdir};

const SOAK: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/sweeps/soak.toml");

/// `manifest.json`'s first memory sample of `stage` taken at `percent` % of the tasks or within
/// the next 10 % (samples are taken as progress is polled), (rss, peak) MiB.
fn memory_at(manifest: &serde_json::Value, stage: &str, percent: u64) -> (f64, f64) {
    let samples = manifest["memory"]
        .as_array()
        .expect("manifest.json has memory samples");
    let s = samples
        .iter()
        .find(|s| {
            let p = s["percent_done"].as_u64().unwrap();
            s["stage"] == stage && (percent..(percent + 10).min(101)).contains(&p)
        })
        .unwrap_or_else(|| panic!("no memory sample '{stage}' at {percent} %: {samples:#?}"));
    (
        s["rss_mib"].as_f64().unwrap(),
        s["peak_rss_mib"].as_f64().unwrap(),
    )
}

#[test]
#[ignore = "a soak of several minutes: cargo nextest run --run-ignored only -E 'test(issue_6_soak)'"]
fn issue_6_soak_of_100_000_orientation_runs_has_flat_memory_and_white_noise_statistics() {
    let cfg = Config::from_file(Path::new(SOAK)).unwrap();
    let exp = Experiment::new(cfg.spec(0)).unwrap();
    let units = cfg.points.len() * cfg.seeds as usize;
    let orientation_runs = units * exp.orientation_count() * exp.passes() as usize;
    assert!(
        orientation_runs >= 100_000,
        "the soak holds {orientation_runs} runs"
    );

    let out = tempdir();
    let status = fogcal()
        .args(["run", SOAK, "--yes", "--quiet", "--out"])
        .arg(out.path())
        .status()
        .unwrap();
    assert!(status.success(), "the soak run failed: {status}");
    let manifest = manifest(out.path());
    assert_eq!(manifest["units_failed"], 0);
    assert_eq!(manifest["units_total"], units);

    // Flat memory while simulating: what a run holds does not grow with the units done. The
    // checkpoint writer (issue 18) holds up to a batch (about a second) of finished units' rows
    // and the buffers of one Parquet write, a steady state reached within the first few
    // batches (41 MiB at 10 %, 103 MiB at 30 %, 110 MiB from 40 % to 100 % on an AMD EPYC):
    // the second half of the run must hold no more than the first half did.
    let (rss_50, peak_50) = memory_at(&manifest, "simulating", 50);
    let (rss_100, peak_100) = memory_at(&manifest, "simulating", 100);
    let (_, peak_tables) = memory_at(&manifest, "tables written", 100);
    eprintln!(
        "soak: {orientation_runs} orientation runs in {:.1} s; RSS at 50 %: {rss_50:.1} MiB \
         (peak {peak_50:.1}), at 100 %: {rss_100:.1} MiB (peak {peak_100:.1}); peak after the \
         tables: {peak_tables:.1} MiB",
        manifest["wall_time_s"].as_f64().unwrap()
    );
    assert!(
        peak_100 <= 1.10 * peak_50 + 10.0,
        "peak RSS grew from {peak_50:.1} MiB at 50 % to {peak_100:.1} MiB at 100 %"
    );
    assert!(
        rss_100 <= 1.10 * rss_50 + 10.0,
        "RSS grew from {rss_50:.1} MiB at 50 % to {rss_100:.1} MiB at 100 %"
    );

    // Statistics over the seeds. The traditional method is linear in the white noise and
    // unbiased: every mean error is within 4.5 standard errors of zero (about 100 cells, so a
    // false alarm has a probability below 1e-3). Both methods' spreads scale with sigma.
    let rows = read_summary(&out.path().join("summary.parquet")).unwrap();
    let mut cells = 0;
    for r in rows.iter().filter(|r| r.method == Method::Traditional) {
        let (mean, sem) = (r.abs_error_mean.unwrap(), r.abs_error_sem.unwrap());
        assert!(
            mean.abs() <= 4.5 * sem,
            "traditional {} {} sigma {:e}: mean error {mean:e} is {:.1} standard errors from 0",
            r.solver,
            r.quantity.name(),
            r.sigma_rad_s,
            mean.abs() / sem
        );
        cells += 1;
    }
    assert!(cells >= 50, "{cells} traditional cells");
    let mut by_cell: BTreeMap<(Method, Solver, Quantity), Vec<&SummaryRow>> = BTreeMap::new();
    for r in &rows {
        let key = (r.method, r.solver, r.quantity);
        by_cell.entry(key).or_default().push(r);
    }
    for ((method, solver, quantity), levels) in &by_cell {
        let (lo, hi) = (levels[0], levels[levels.len() - 1]);
        let ratio = hi.abs_error_std.unwrap() / lo.abs_error_std.unwrap();
        let expected = hi.sigma_rad_s / lo.sigma_rad_s;
        assert!(
            (ratio / expected - 1.0).abs() < 0.02,
            "{method} {solver} {}: the error spread grows {ratio:.3}x for {expected}x sigma",
            quantity.name()
        );
    }
}
