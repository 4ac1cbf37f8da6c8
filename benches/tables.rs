//! Benchmarks of the tables at the end of a sweep (issue 18, item 4): writing and reading an
//! `estimates` table of the soak's size (550 044 rows: its content checksum, frame and zstd
//! Parquet), and merging it from checkpoint batches whose units interleave (the sorted merge
//! `fogcal run` does with more than one thread). Throughput is reported in rows per second.

use std::path::PathBuf;

use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use fogcal::model::calibration::Solver;
use fogcal::model::coefficients::Quantity;
use fogcal::model::spec::Method;
use fogcal::store::tables::{EstimateRow, merge_parquet, read_estimates, write_estimates};

/// The soak's `estimates` rows: 550 044.
const ROWS: usize = 550_044;

/// `n` rows of units (grid point, seed) in key order, every method x solver x quantity of a pass.
fn rows(n: usize) -> Vec<EstimateRow> {
    let mut out = Vec::with_capacity(n);
    let mut i = 0u32;
    'units: for seed in 0.. {
        for pass in 0..2 {
            for method in Method::STATIC {
                for solver in [Solver::ALL[0], Solver::ALL[1]] {
                    for quantity in Quantity::ALL.into_iter().take(12) {
                        if out.len() == n {
                            break 'units;
                        }
                        let truth = 1e-4 * f64::from(i % 97 + 1);
                        let estimate = truth * (1.0 + 1e-3 * f64::from(i % 13));
                        out.push(EstimateRow {
                            sigma_index: seed % 3,
                            sigma_rad_s: 1e-7,
                            arw_rad_sqrt_s: 1e-8,
                            seed,
                            pass,
                            method,
                            solver,
                            quantity,
                            truth,
                            estimate,
                            abs_error: estimate - truth,
                            rel_error: Some((estimate - truth) / truth),
                            filter_std: None,
                            axes: Vec::new(),
                        });
                        i += 1;
                    }
                }
            }
        }
    }
    out.sort_by_key(|r| (r.sigma_index, r.seed));
    out
}

fn scratch(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("fogcal-bench-tables-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    dir.join(name)
}

fn tables(c: &mut Criterion) {
    let all = rows(ROWS);
    let mut g = c.benchmark_group("tables");
    g.sample_size(10);
    g.throughput(Throughput::Elements(ROWS as u64));
    let file = scratch("estimates.parquet");
    g.bench_function("write_estimates_550k", |b| {
        b.iter(|| write_estimates(&file, &all).unwrap())
    });
    g.bench_function("read_estimates_550k", |b| {
        b.iter(|| read_estimates(&file).unwrap())
    });
    // Nine batches whose units interleave (unit u in batch u % 9), as the soak's checkpoints.
    let batches: Vec<PathBuf> = (0..9)
        .map(|k| {
            let part: Vec<EstimateRow> = all
                .iter()
                .filter(|r| (r.sigma_index + 3 * r.seed) % 9 == k)
                .cloned()
                .collect();
            let path = scratch(&format!("batch-{k}.parquet"));
            write_estimates(&path, &part).unwrap();
            path
        })
        .collect();
    let merged = scratch("merged.parquet");
    g.bench_function("merge_sorted_9_batches_550k", |b| {
        b.iter(|| merge_parquet(&batches, &merged, &["sigma_index", "seed"]).unwrap())
    });
    g.finish();
    let _ = std::fs::remove_dir_all(file.parent().unwrap());
}

criterion_group!(benches, tables);
criterion_main!(benches);
