//! Issue 18 item 4: the merge and summary of a sweep with a million `estimates` rows
//! (`sweeps/tables-1e6.toml`) in seconds and bounded memory (targets: 10 s, 500 MB).
//!
//! A measurement rather than a check of speed (the machine may be shared): it runs the sweep
//! whole and as two shards, times `fogcal merge` and `fogcal summary` and prints the figures,
//! and asserts what does not depend on the load: a million rows, the merge's peak memory within
//! 500 MB, and the merged tables the same bytes as the unsharded run's. Ignored by the ordinary
//! test command; in release (the figures of docs/performance.md):
//! `cargo nextest run --release --run-ignored only -E 'test(issue_18_tables_of_a_million)' --no-capture`.

use std::path::Path;
use std::time::Instant;

use fogcal::store::tables::read_summary;

use crate::support::{fogcal_ok, manifest, tempdir};

const SWEEP: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/sweeps/tables-1e6.toml");

/// The peak RSS (MiB) of the process that wrote the tables of `dir`, from its manifest.
fn tables_peak_mib(dir: &Path) -> f64 {
    let m = manifest(dir);
    let samples = m["memory"].as_array().expect("memory samples");
    let last = samples.last().expect("a sample after the tables");
    assert_eq!(last["stage"], "tables written");
    last["peak_rss_mib"].as_f64().unwrap()
}

#[test]
#[ignore = "a measurement of about a minute in release: see the module's doc"]
fn issue_18_tables_of_a_million_estimate_rows_merge_in_bounded_memory() {
    let whole = tempdir();
    let out = whole.path().to_str().unwrap();
    let t = Instant::now();
    fogcal_ok(["run", SWEEP, "--yes", "--quiet", "--out", out]);
    eprintln!("fogcal run (whole): {:.1} s", t.elapsed().as_secs_f64());

    let sharded = tempdir();
    let dir = sharded.path().to_str().unwrap();
    for shard in ["0/2", "1/2"] {
        fogcal_ok([
            "run", SWEEP, "--yes", "--quiet", "--shard", shard, "--out", dir,
        ]);
    }
    let t = Instant::now();
    fogcal_ok(["merge", dir]);
    let merge_s = t.elapsed().as_secs_f64();
    let t = Instant::now();
    fogcal_ok(["summary", dir]);
    let summary_s = t.elapsed().as_secs_f64();
    let peak = tables_peak_mib(sharded.path());
    eprintln!(
        "fogcal merge: {merge_s:.1} s, peak {peak:.0} MiB; fogcal summary: {summary_s:.2} s; \
         fogcal run's tables: peak {:.0} MiB",
        tables_peak_mib(whole.path())
    );

    let rows: u32 = read_summary(&sharded.path().join("summary.parquet"))
        .unwrap()
        .iter()
        .map(|r| r.n_total)
        .sum();
    assert!(rows >= 1_000_000, "{rows} estimates rows");
    assert!(
        peak <= 500.0 * 1e6 / (1 << 20) as f64,
        "merge peak {peak} MiB"
    );
    for table in ["runs.parquet", "estimates.parquet", "summary.parquet"] {
        let read = |d: &Path| std::fs::read(d.join(table)).unwrap();
        assert!(
            read(whole.path()) == read(sharded.path()),
            "{table}: the merged shards differ from the whole run"
        );
    }
}
