//! The final tables of a run, assembled from partial files: the checkpoints of its units
//! (`fogcal run`) or the partial tables of its shards (`fogcal merge`), through the same code.
//!
//! Units are in key order ([`crate::engine::plan::units`]: grid point, then seed), each
//! checkpoint batch holds its units in that order and each unit's rows sorted
//! ([`crate::store::records::rows`]). When no two batches' unit ranges interleave (one thread,
//! or shards), the tables are the batches concatenated in the order of their units: no sort
//! keys, which keeps polars' merge streaming and the memory flat in the size of the sweep. When
//! some do (units that finished out of plan order on either side of a batch's write, as soon as
//! two threads run), the merge sorts every batch's rows by the unit key (`sigma_index`, `seed`),
//! stably, in the same streaming query that writes the table: each unit's rows keep their
//! order, and since a unit is in one batch only, the rows come out in the same order, and the
//! file in the same bytes, whatever the batches. That sort holds the table's rows in memory
//! (the fogcal-side sort it replaced did too, and decoded and wrote every row twice more:
//! 1.6 s of the soak's 3.5 s of tables).

use std::path::{Path, PathBuf};

use crate::store::checkpoint::Batch;
use crate::store::run_dir::{self, RunDir};
use crate::store::tables::{self, PredictedRow, SummaryRow, TableError};

/// The unit key: the sort that puts interleaved batches' rows in unit order.
const UNIT_KEY: &[&str] = &["sigma_index", "seed"];

/// Writes the tables of the run in `dir` from the checkpoint `batches` (complete, disjoint, in
/// any order). With no batch (every unit failed) the tables are written without rows, so that
/// they exist (and a shard's still merges with the others). The summary's prediction columns
/// come from `predictions` (computed by the caller: `crate::analysis::predict`).
pub fn write_run_tables(
    dir: &RunDir,
    batches: &[Batch],
    predictions: &[PredictedRow],
) -> Result<(), TableError> {
    let statistics = write_unit_tables(dir, batches)?;
    write_run_summary(dir, &statistics, predictions)
}

/// The summary's rows without their prediction columns: its statistics, computed from the
/// `estimates` table [`write_unit_tables`] has written.
#[derive(Debug, Clone)]
pub struct SummaryStatistics(Vec<SummaryRow>);

/// The first part of [`write_run_tables`], all that needs no predictions (`fogcal run` does it
/// while its predictions may still be computed): `runs` and `estimates`, and the summary's
/// statistics from the `estimates` just written.
pub fn write_unit_tables(dir: &RunDir, batches: &[Batch]) -> Result<SummaryStatistics, TableError> {
    let scratch = dir.checkpoints();
    if batches.is_empty() {
        let empty = dir.empty_checkpoint();
        tables::write_runs(&empty.runs, &[])?;
        tables::write_estimates(&empty.estimates, &[])?;
        let written = UnitTables {
            runs_in: std::slice::from_ref(&empty.runs),
            est_in: std::slice::from_ref(&empty.estimates),
            out: dir,
            scratch: &scratch,
            sort_by: &[],
        }
        .write_with_statistics();
        let _ = std::fs::remove_file(&empty.runs);
        let _ = std::fs::remove_file(&empty.estimates);
        return written;
    }
    let (order, interleaved) = in_unit_order(batches);
    let runs: Vec<PathBuf> = order.iter().map(|b| b.files.runs.clone()).collect();
    let estimates: Vec<PathBuf> = order.iter().map(|b| b.files.estimates.clone()).collect();
    UnitTables {
        runs_in: &runs,
        est_in: &estimates,
        out: dir,
        scratch: &scratch,
        sort_by: if interleaved { UNIT_KEY } else { &[] },
    }
    .write_with_statistics()
}

/// The second part of [`write_run_tables`]: `summary`, its `statistics` from
/// [`write_unit_tables`] and its prediction columns from `predictions`.
pub fn write_run_summary(
    dir: &RunDir,
    statistics: &SummaryStatistics,
    predictions: &[PredictedRow],
) -> Result<(), TableError> {
    tables::write_summary_of_rows(&dir.summary(), &statistics.0, predictions)
}

/// The batches in the order of their first units, and whether any two of them interleave (a
/// batch starts before the one before it ends).
fn in_unit_order(batches: &[Batch]) -> (Vec<&Batch>, bool) {
    let key = |u: &crate::model::experiment::UnitNoise| (u.sigma_index, u.seed);
    let range = |b: &Batch| (key(&b.units[0]), key(&b.units[b.units.len() - 1]));
    let mut order: Vec<&Batch> = batches.iter().collect();
    order.sort_by_key(|b| range(b));
    let interleaved = order.windows(2).any(|w| range(w[1]).0 <= range(w[0]).1);
    (order, interleaved)
}

/// Writes `runs.parquet`, `estimates.parquet` and `summary.parquet` into `out` from the partial
/// files `runs_in` / `est_in`, concatenated in the order given; `scratch` holds the intermediate
/// files; `predictions` fill the summary's prediction columns.
pub fn write_tables(
    runs_in: &[PathBuf],
    est_in: &[PathBuf],
    out: &RunDir,
    scratch: &Path,
    predictions: &[PredictedRow],
) -> Result<(), TableError> {
    let statistics = UnitTables {
        runs_in,
        est_in,
        out,
        scratch,
        sort_by: &[],
    }
    .write_with_statistics()?;
    write_run_summary(out, &statistics, predictions)
}

/// Up to this many rows in the inputs of `runs` and `estimates` together, `runs` is merged on
/// a thread of its own while `estimates` is: each table is a chain of fixed costs and
/// stretches on one core (opening, decoding, encoding, the read-back check), so the two
/// overlap (the soak, 750 000 rows: about 0.1 s of its ~1 s of tables, for ~60 MB more at its
/// peak). Beyond it they go one after the other, so that the peak memory stays that of the
/// larger sorted merge alone (10^6 `estimates` rows: 430 MiB one after the other, 541 MiB side
/// by side; issue 18's target is 500 MB).
const SIDE_BY_SIDE_ROWS: usize = 800_000;

/// The `runs` and `estimates` tables of `out`, merged from the partial files `runs_in` and
/// `est_in` (in that order, sorted stably by the columns `sort_by` if any).
struct UnitTables<'a> {
    runs_in: &'a [PathBuf],
    est_in: &'a [PathBuf],
    out: &'a RunDir,
    scratch: &'a Path,
    sort_by: &'a [&'a str],
}

impl UnitTables<'_> {
    /// [`Self::write`], then the summary's statistics from the `estimates` written.
    fn write_with_statistics(&self) -> Result<SummaryStatistics, TableError> {
        self.write()?;
        // merge_parquet has verified the estimates' content checksum as it wrote them.
        tables::summary_of_verified(&self.out.estimates(), &self.out.summary())
            .map(SummaryStatistics)
    }

    /// Both tables, side by side up to [`SIDE_BY_SIDE_ROWS`]: the same bytes either way, each
    /// file being a function of its inputs alone.
    fn write(&self) -> Result<(), TableError> {
        let rows = tables::parquet_rows(self.runs_in)? + tables::parquet_rows(self.est_in)?;
        self.write_side_by_side(rows <= SIDE_BY_SIDE_ROWS)
    }

    /// Both tables, side by side if `side_by_side`, else one after the other.
    fn write_side_by_side(&self, side_by_side: bool) -> Result<(), TableError> {
        if !side_by_side {
            self.runs()?;
            return self.estimates();
        }
        let (runs, estimates) = std::thread::scope(|s| {
            let runs = s.spawn(|| self.runs());
            let estimates = self.estimates();
            (runs.join(), estimates)
        });
        // The error of `runs` first, as when they go one after the other.
        runs.unwrap_or_else(|panic| std::panic::resume_unwind(panic))?;
        estimates
    }

    fn runs(&self) -> Result<(), TableError> {
        merge_in_stages(
            self.runs_in,
            &self.out.runs(),
            self.scratch,
            "runs",
            self.sort_by,
        )
    }

    fn estimates(&self) -> Result<(), TableError> {
        merge_in_stages(
            self.est_in,
            &self.out.estimates(),
            self.scratch,
            "estimates",
            self.sort_by,
        )
    }
}

/// polars' scan holds buffers for every input at once, so its memory grows with the number of
/// files; merging at most this many at a time keeps the peak flat in the size of the sweep.
const MERGE_FAN_IN: usize = 16;

/// Concatenate `inputs` (in order; sorted stably by `sort_by` if any) into `output`, through
/// intermediate files in `scratch` when there are more than [`MERGE_FAN_IN`] of them. Sorting
/// each stage, then the stages, gives the rows of one sort of all the inputs: the sort is
/// stable and the stages keep the inputs' order.
fn merge_in_stages(
    inputs: &[PathBuf],
    output: &Path,
    scratch: &Path,
    table: &str,
    sort_by: &[&str],
) -> Result<(), TableError> {
    if inputs.len() <= MERGE_FAN_IN {
        return tables::merge_parquet(inputs, output, sort_by);
    }
    let mut stage = Vec::new();
    for (i, chunk) in inputs.chunks(MERGE_FAN_IN).enumerate() {
        let path = run_dir::merge_stage_file(scratch, table, inputs.len(), i);
        tables::merge_parquet(chunk, &path, sort_by)?;
        stage.push(path);
    }
    let result = merge_in_stages(&stage, output, scratch, table, sort_by);
    for p in &stage {
        let _ = std::fs::remove_file(p);
    }
    result
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::store::tables::RunRow;

    fn row(seed: u32, orientation: u32) -> RunRow {
        RunRow {
            sigma_index: 0,
            sigma_rad_s: 1e-7,
            arw_rad_sqrt_s: 1e-8,
            seed,
            pass: 0,
            orientation,
            method: crate::model::spec::Method::Paper,
            drift_n_rad_s: f64::from(seed) * 1e-9,
            drift_up_rad_s: 0.0,
            drift_e_rad_s: -f64::from(orientation),
            s_d: 0.5,
            fit_rms_dv_e_m_s: Some(1e-6),
            fit_rms_att_n_rad: None,
            fit_rms_dv_n_m_s: Some(2e-6),
            fit_rms_att_e_rad: None,
            fit_rms_dr_n_m: None,
            fit_rms_dr_e_m: None,
            fit_rms_att_up_rad: None,
            axes: Vec::new(),
        }
    }

    #[test]
    fn staged_merge_is_the_concatenation_in_input_order() {
        let dir = tempfile::tempdir().unwrap();
        let n = 3 * MERGE_FAN_IN + 5; // two stages
        let mut inputs = Vec::new();
        let mut expected = Vec::new();
        for seed in 0..n as u32 {
            let rows = vec![row(seed, 1), row(seed, 2)];
            let path = dir.path().join(format!("u-{seed:06}.runs.parquet"));
            tables::write_runs(&path, &rows).unwrap();
            inputs.push(path);
            expected.extend(rows);
        }
        let out = dir.path().join("runs.parquet");
        merge_in_stages(&inputs, &out, dir.path(), "runs", &[]).unwrap();
        assert_eq!(tables::read_runs(&out).unwrap(), expected);
        // The intermediate files are gone.
        let left: Vec<_> = std::fs::read_dir(dir.path())
            .unwrap()
            .filter_map(|e| e.ok())
            .filter(|e| e.file_name().to_string_lossy().starts_with("merge-"))
            .collect();
        assert!(left.is_empty());
    }

    /// A checkpoint batch of the units `seeds` (grid point 0), two rows each, written to disk.
    fn batch(dir: &RunDir, index: u32, seeds: &[u32]) -> (Batch, Vec<RunRow>) {
        let files = dir.batch(index);
        let rows: Vec<RunRow> = seeds.iter().flat_map(|&s| [row(s, 1), row(s, 2)]).collect();
        tables::write_runs(&files.runs, &rows).unwrap();
        tables::write_estimates(&files.estimates, &[]).unwrap();
        let units = seeds
            .iter()
            .map(|&seed| crate::model::experiment::UnitNoise {
                sigma_index: 0,
                sigma_rad_s: 1e-7,
                seed,
            })
            .collect();
        let name = run_dir::CheckpointName::Batch(index);
        (Batch { name, files, units }, rows)
    }

    #[test]
    fn interleaved_batches_give_the_rows_in_unit_order_and_the_same_bytes_as_ordered_ones() {
        let tmp = tempfile::tempdir().unwrap();
        let write = |name: &str, layout: &[&[u32]]| {
            let dir = RunDir::new(tmp.path().join(name));
            std::fs::create_dir_all(dir.checkpoints()).unwrap();
            let batches: Vec<Batch> = layout
                .iter()
                .enumerate()
                .map(|(i, seeds)| batch(&dir, i as u32, seeds).0)
                .collect();
            let (_, interleaved) = in_unit_order(&batches);
            write_run_tables(&dir, &batches, &[]).unwrap();
            (interleaved, std::fs::read(dir.runs()).unwrap(), dir)
        };
        // Seeds 0..6 finished out of order across three batches, written in any order.
        let (interleaved, bytes, dir) = write("mixed", &[&[3, 5], &[0, 1, 4], &[2]]);
        assert!(interleaved);
        let expected: Vec<RunRow> = (0..6).flat_map(|s| [row(s, 1), row(s, 2)]).collect();
        assert_eq!(tables::read_runs(&dir.runs()).unwrap(), expected);
        let (interleaved, ordered, _) = write("ordered", &[&[0, 1, 2], &[3, 4, 5]]);
        assert!(!interleaved);
        assert_eq!(bytes, ordered);
    }

    #[test]
    fn tables_side_by_side_are_the_bytes_of_tables_one_after_the_other() {
        let tmp = tempfile::tempdir().unwrap();
        let source = RunDir::new(tmp.path().join("source"));
        std::fs::create_dir_all(source.checkpoints()).unwrap();
        let batches = [batch(&source, 0, &[2, 0]).0, batch(&source, 1, &[1, 3]).0];
        let runs_in: Vec<PathBuf> = batches.iter().map(|b| b.files.runs.clone()).collect();
        let est_in: Vec<PathBuf> = batches.iter().map(|b| b.files.estimates.clone()).collect();
        let written = |name: &str, side_by_side: bool| {
            let out = RunDir::new(tmp.path().join(name));
            std::fs::create_dir_all(out.checkpoints()).unwrap();
            let tables = UnitTables {
                runs_in: &runs_in,
                est_in: &est_in,
                out: &out,
                scratch: &out.checkpoints(),
                sort_by: UNIT_KEY,
            };
            tables.write_side_by_side(side_by_side).unwrap();
            [out.runs(), out.estimates()].map(|p| std::fs::read(p).unwrap())
        };
        let apart = written("apart", false);
        assert_eq!(written("beside", true), apart);
        let expected: Vec<RunRow> = (0..4).flat_map(|s| [row(s, 1), row(s, 2)]).collect();
        assert_eq!(
            tables::read_runs(&tmp.path().join("beside/runs.parquet")).unwrap(),
            expected
        );
    }

    #[test]
    fn a_failed_runs_merge_is_reported_when_the_tables_go_side_by_side() {
        let tmp = tempfile::tempdir().unwrap();
        let dir = RunDir::new(tmp.path().join("run"));
        std::fs::create_dir_all(dir.checkpoints()).unwrap();
        let (good, _) = batch(&dir, 0, &[0, 1]);
        let missing = dir.checkpoints().join("b-000009.runs.parquet");
        let runs_in = vec![good.files.runs.clone(), missing];
        let tables = UnitTables {
            runs_in: &runs_in,
            est_in: std::slice::from_ref(&good.files.estimates),
            out: &dir,
            scratch: &dir.checkpoints(),
            sort_by: &[],
        };
        let err = tables.write_side_by_side(true).unwrap_err().to_string();
        assert!(err.contains("b-000009.runs.parquet"), "{err}");
        assert!(!dir.runs().exists());
    }
}
