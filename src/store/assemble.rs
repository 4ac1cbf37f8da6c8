//! The final tables of a run: `runs`, `estimates` and `summary`, from the checkpoint batches of
//! its units (`fogcal run`) or from the partial tables of its shards (`fogcal merge`).
//!
//! Units are in key order ([`crate::engine::plan::units`]: grid point, then seed), each unit's
//! rows sorted ([`crate::store::records::rows`]). A run's tables are the rows of its units in
//! that order, whichever batches hold them and however they interleave (units finish out of
//! plan order on either side of a batch's write as soon as two threads run): the units of every
//! batch are indexed, then read in plan order and encoded in Parquet once, through the streaming
//! sink of every table, in row groups of 65 536 rows. The file is thus a function of the rows
//! alone, the same bytes whatever the batches. Memory: the batch files' bytes (the compact
//! records of [`crate::store::batch_file`]) and the columns of the table being written (of both
//! tables when they are written side by side, up to 800 000 rows together).
//!
//! A merge of shards concatenates their partial Parquet tables in order, streaming (no sort:
//! shards hold consecutive unit ranges), through intermediate files when there are many.

use std::path::{Path, PathBuf};

use crate::store::batch_file::{BatchFile, UnitId};
use crate::store::checkpoint::{Batch, BatchFiles};
use crate::store::run_dir::{self, RunDir};
use crate::store::tables::{
    self, EstimateRow, PredictedRow, RunRow, Summariser, SummaryRow, TableError,
};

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
/// `estimates` rows [`write_unit_tables`] has written.
#[derive(Debug, Clone)]
pub struct SummaryStatistics(Vec<SummaryRow>);

/// The first part of [`write_run_tables`], all that needs no predictions (`fogcal run` does it
/// while its predictions may still be computed): `runs` and `estimates`, and the summary's
/// statistics from the `estimates` rows as they are written (the same bits as from the file:
/// `tables::Summariser`).
pub fn write_unit_tables(dir: &RunDir, batches: &[Batch]) -> Result<SummaryStatistics, TableError> {
    let sources = Sources::read(batches)?;
    let together = sources.rows()? <= SIDE_BY_SIDE_ROWS && more_than_one_thread();
    let summariser = write_runs_and_estimates(dir, &sources, together)?;
    tables::finished_summary(&dir.estimates(), summariser).map(SummaryStatistics)
}

/// The summary's statistics from the `estimates` of `dir` just merged: the merge has verified
/// its content checksum as it wrote it.
fn statistics_of_written(dir: &RunDir) -> Result<SummaryStatistics, TableError> {
    tables::summary_of_verified(&dir.estimates()).map(SummaryStatistics)
}

/// `runs` and `estimates` from `sources`, on two threads if `together` (the same bytes either
/// way, each file being a function of the rows alone); the summary's statistics of the
/// `estimates` rows.
fn write_runs_and_estimates(
    dir: &RunDir,
    sources: &Sources,
    together: bool,
) -> Result<Summariser, TableError> {
    let order = sources.plan_order()?;
    let runs = || {
        tables::write_runs_from(
            &dir.runs(),
            order.iter().map(|&(_, b, i)| sources.runs(b, i)),
        )
    };
    let estimates = || {
        let mut summariser = Summariser::default();
        let pieces = order.iter().map(|&(_, b, i)| {
            let rows = sources.estimates(b, i)?;
            rows.iter().for_each(|r| summariser.add_row(r));
            Ok(rows)
        });
        tables::write_estimates_from(&dir.estimates(), pieces)?;
        Ok(summariser)
    };
    side_by_side(together, runs, estimates)
}

/// Whether the process may run two tables at once: not when its threads are capped at one
/// (`fogcal run --threads 1` sizes rayon's global pool so).
fn more_than_one_thread() -> bool {
    rayon::current_num_threads() > 1
}

/// Runs `runs` and `estimates`, on two threads if `together`, else one after the other; the
/// error of `runs` first, as when they go one after the other.
fn side_by_side<T>(
    together: bool,
    runs: impl FnOnce() -> Result<(), TableError> + Send,
    estimates: impl FnOnce() -> Result<T, TableError>,
) -> Result<T, TableError> {
    if !together {
        runs()?;
        return estimates();
    }
    let (runs, estimates) = std::thread::scope(|s| {
        let runs = s.spawn(runs);
        let estimates = estimates();
        (runs.join(), estimates)
    });
    runs.unwrap_or_else(|panic| std::panic::resume_unwind(panic))?;
    estimates
}

/// The rows of the checkpoints of a run, read back: batch files as their checked bytes (each
/// unit decoded when the tables need it), Parquet pairs of earlier versions of fogcal decoded
/// whole.
struct Sources(Vec<Source>);

enum Source {
    Records(BatchFile),
    Parquet(Vec<(UnitId, Vec<RunRow>, Vec<EstimateRow>)>),
}

impl Sources {
    fn read(batches: &[Batch]) -> Result<Self, TableError> {
        batches
            .iter()
            .map(|b| match &b.files {
                BatchFiles::Records(path) => {
                    BatchFile::read(path)
                        .map(Source::Records)
                        .map_err(|e| TableError::Checkpoint {
                            path: path.clone(),
                            detail: e.to_string(),
                        })
                }
                BatchFiles::Parquet(files) => {
                    let runs = tables::read_runs(&files.runs)?;
                    let estimates = tables::read_estimates(&files.estimates)?;
                    Ok(Source::Parquet(by_unit(runs, estimates)))
                }
            })
            .collect::<Result<_, _>>()
            .map(Self)
    }

    /// Every unit as (its id, its source, its index there), in plan order. A unit in two
    /// checkpoints (which [`crate::store::checkpoint::scan`] never leaves) is an error.
    fn plan_order(&self) -> Result<Vec<(UnitId, usize, usize)>, TableError> {
        let mut order: Vec<(UnitId, usize, usize)> = Vec::new();
        for (b, source) in self.0.iter().enumerate() {
            match source {
                Source::Records(file) => {
                    order.extend(file.units().enumerate().map(|(i, id)| (id, b, i)));
                }
                Source::Parquet(units) => {
                    order.extend(units.iter().enumerate().map(|(i, u)| (u.0, b, i)));
                }
            }
        }
        order.sort_unstable();
        if let Some(w) = order.windows(2).find(|w| w[0].0 == w[1].0) {
            let (sigma_index, seed) = w[0].0;
            return Err(TableError::Checkpoint {
                path: self.path(w[1].1),
                detail: format!(
                    "unit (grid point {sigma_index}, seed {seed}) is in two checkpoints"
                ),
            });
        }
        Ok(order)
    }

    /// The rows of both tables together (for [`SIDE_BY_SIDE_ROWS`]).
    fn rows(&self) -> Result<usize, TableError> {
        let mut rows = 0;
        for (b, source) in self.0.iter().enumerate() {
            match source {
                Source::Records(file) => {
                    for i in 0..file.units().len() {
                        let (r, e) = file.row_counts(i).map_err(|e| self.error(b, e))?;
                        rows += r + e;
                    }
                }
                Source::Parquet(units) => {
                    rows += units.iter().map(|u| u.1.len() + u.2.len()).sum::<usize>();
                }
            }
        }
        Ok(rows)
    }

    fn runs(&self, b: usize, i: usize) -> Result<Vec<RunRow>, TableError> {
        match &self.0[b] {
            Source::Records(file) => file.unit_runs(i).map_err(|e| self.error(b, e)),
            Source::Parquet(units) => Ok(units[i].1.clone()),
        }
    }

    fn estimates(&self, b: usize, i: usize) -> Result<Vec<EstimateRow>, TableError> {
        match &self.0[b] {
            Source::Records(file) => file.unit_estimates(i).map_err(|e| self.error(b, e)),
            Source::Parquet(units) => Ok(units[i].2.clone()),
        }
    }

    fn path(&self, b: usize) -> PathBuf {
        match &self.0[b] {
            Source::Records(file) => file.path().to_path_buf(),
            Source::Parquet(_) => PathBuf::from("a Parquet checkpoint"),
        }
    }

    fn error(&self, b: usize, e: crate::store::batch_file::BatchFileError) -> TableError {
        TableError::Checkpoint {
            path: self.path(b),
            detail: e.to_string(),
        }
    }
}

/// The rows of a Parquet pair by unit, in the order of its rows (each unit's contiguous).
fn by_unit(
    runs: Vec<RunRow>,
    estimates: Vec<EstimateRow>,
) -> Vec<(UnitId, Vec<RunRow>, Vec<EstimateRow>)> {
    let mut units: Vec<(UnitId, Vec<RunRow>, Vec<EstimateRow>)> = Vec::new();
    let at = |id: UnitId, units: &mut Vec<(UnitId, Vec<RunRow>, Vec<EstimateRow>)>| match units
        .iter()
        .rposition(|u| u.0 == id)
    {
        Some(i) => i,
        None => {
            units.push((id, Vec::new(), Vec::new()));
            units.len() - 1
        }
    };
    for r in runs {
        let i = at((r.sigma_index, r.seed), &mut units);
        units[i].1.push(r);
    }
    for e in estimates {
        let i = at((e.sigma_index, e.seed), &mut units);
        units[i].2.push(e);
    }
    units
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
    let rows = tables::parquet_rows(runs_in)? + tables::parquet_rows(est_in)?;
    side_by_side(
        rows <= SIDE_BY_SIDE_ROWS && more_than_one_thread(),
        || merge_in_stages(runs_in, &out.runs(), scratch, "runs"),
        || merge_in_stages(est_in, &out.estimates(), scratch, "estimates"),
    )?;
    write_run_summary(out, &statistics_of_written(out)?, predictions)
}

/// Up to this many rows in `runs` and `estimates` together, the two tables are written on two
/// threads: each is a chain of fixed costs and stretches on one core (building the columns,
/// encoding, the read-back check), so the two overlap. Beyond it they go one after the other,
/// so that the peak memory stays that of the larger table alone (10^6 `estimates` rows; issue
/// 18's target is 500 MB).
const SIDE_BY_SIDE_ROWS: usize = 800_000;

/// polars' scan holds buffers for every input at once, so its memory grows with the number of
/// files; merging at most this many at a time keeps the peak flat in the size of the sweep.
const MERGE_FAN_IN: usize = 16;

/// Concatenate `inputs` (in order) into `output`, through intermediate files in `scratch` when
/// there are more than [`MERGE_FAN_IN`] of them.
fn merge_in_stages(
    inputs: &[PathBuf],
    output: &Path,
    scratch: &Path,
    table: &str,
) -> Result<(), TableError> {
    if inputs.len() <= MERGE_FAN_IN {
        return tables::merge_parquet(inputs, output, &[]);
    }
    let mut stage = Vec::new();
    for (i, chunk) in inputs.chunks(MERGE_FAN_IN).enumerate() {
        let path = run_dir::merge_stage_file(scratch, table, inputs.len(), i);
        tables::merge_parquet(chunk, &path, &[])?;
        stage.push(path);
    }
    let result = merge_in_stages(&stage, output, scratch, table);
    for p in &stage {
        let _ = std::fs::remove_file(p);
    }
    result
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::experiment::UnitNoise;
    use crate::store::batch_file::{self, UnitRecord};
    use crate::store::run_dir::CheckpointName;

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

    fn estimate(seed: u32, quantity: crate::model::coefficients::Quantity) -> EstimateRow {
        EstimateRow {
            sigma_index: 0,
            sigma_rad_s: 1e-7,
            arw_rad_sqrt_s: 1e-8,
            seed,
            pass: 0,
            method: crate::model::spec::Method::Paper,
            solver: crate::model::calibration::Solver::ClosedForm,
            quantity,
            truth: 0.5,
            estimate: 0.5 + f64::from(seed) * 1e-3,
            abs_error: f64::from(seed) * 1e-3,
            rel_error: Some(f64::from(seed) * 2e-3),
            filter_std: None,
            axes: Vec::new(),
        }
    }

    /// The rows of unit `seed` (grid point 0): two `runs`, two `estimates`.
    fn unit_rows(seed: u32) -> (Vec<RunRow>, Vec<EstimateRow>) {
        use crate::model::coefficients::Quantity;
        (
            vec![row(seed, 1), row(seed, 2)],
            vec![estimate(seed, Quantity::DkX), estimate(seed, Quantity::DkY)],
        )
    }

    fn unit(seed: u32) -> UnitNoise {
        UnitNoise {
            sigma_index: 0,
            sigma_rad_s: 1e-7,
            seed,
        }
    }

    /// A checkpoint batch file of the units `seeds` (in plan order within it).
    fn batch(dir: &RunDir, index: u32, seeds: &[u32]) -> Batch {
        let mut seeds = seeds.to_vec();
        seeds.sort_unstable();
        let records: Vec<UnitRecord> = seeds
            .iter()
            .map(|&s| {
                let (r, e) = unit_rows(s);
                UnitRecord::new(&unit(s), &r, &e).unwrap()
            })
            .collect();
        let path = dir.batch_file(index);
        tables::write_bytes_atomic(&path, &batch_file::encode(index, &records)).unwrap();
        Batch {
            name: CheckpointName::Batch(index),
            files: BatchFiles::Records(path),
            units: seeds.iter().map(|&s| unit(s)).collect(),
        }
    }

    /// A checkpoint of the units `seeds` as fogcal wrote them before the batch files.
    fn parquet_batch(dir: &RunDir, index: u32, seeds: &[u32]) -> Batch {
        let files = dir.batch(index);
        let (runs, estimates): (Vec<Vec<RunRow>>, Vec<Vec<EstimateRow>>) =
            seeds.iter().map(|&s| unit_rows(s)).unzip();
        tables::write_runs(&files.runs, &runs.concat()).unwrap();
        tables::write_estimates(&files.estimates, &estimates.concat()).unwrap();
        Batch {
            name: CheckpointName::Batch(index),
            files: BatchFiles::Parquet(files),
            units: seeds.iter().map(|&s| unit(s)).collect(),
        }
    }

    fn run_dir(tmp: &Path, name: &str) -> RunDir {
        let dir = RunDir::new(tmp.join(name));
        std::fs::create_dir_all(dir.checkpoints()).unwrap();
        dir
    }

    fn tables_of(dir: &RunDir) -> [Vec<u8>; 3] {
        [dir.runs(), dir.estimates(), dir.summary()].map(|p| std::fs::read(p).unwrap())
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
        merge_in_stages(&inputs, &out, dir.path(), "runs").unwrap();
        assert_eq!(tables::read_runs(&out).unwrap(), expected);
        // The intermediate files are gone.
        let left: Vec<_> = std::fs::read_dir(dir.path())
            .unwrap()
            .filter_map(|e| e.ok())
            .filter(|e| e.file_name().to_string_lossy().starts_with("merge-"))
            .collect();
        assert!(left.is_empty());
    }

    #[test]
    fn interleaved_batches_give_the_rows_in_unit_order_and_the_same_bytes_as_ordered_ones() {
        let tmp = tempfile::tempdir().unwrap();
        let write = |name: &str, layout: &[&[u32]], parquet: usize| {
            let dir = run_dir(tmp.path(), name);
            let batches: Vec<Batch> = layout
                .iter()
                .enumerate()
                .map(|(i, seeds)| {
                    if i == parquet {
                        parquet_batch(&dir, i as u32, seeds)
                    } else {
                        batch(&dir, i as u32, seeds)
                    }
                })
                .collect();
            write_run_tables(&dir, &batches, &[]).unwrap();
            dir
        };
        // Seeds 0..6 finished out of order across three batches, written in any order, one
        // of them a Parquet pair of an earlier fogcal.
        let mixed = write("mixed", &[&[3, 5], &[0, 1, 4], &[2]], 1);
        let (runs, estimates): (Vec<Vec<RunRow>>, Vec<Vec<EstimateRow>>) =
            (0..6).map(unit_rows).unzip();
        assert_eq!(tables::read_runs(&mixed.runs()).unwrap(), runs.concat());
        assert_eq!(
            tables::read_estimates(&mixed.estimates()).unwrap(),
            estimates.concat()
        );
        let ordered = write("ordered", &[&[0, 1, 2], &[3, 4, 5]], usize::MAX);
        assert_eq!(tables_of(&mixed), tables_of(&ordered));
        // The bytes of a merge of Parquet files of these rows (the tables of fogcal before).
        let merged = run_dir(tmp.path(), "merged");
        let (runs_in, est_in) = (tmp.path().join("r.parquet"), tmp.path().join("e.parquet"));
        tables::write_runs(&runs_in, &runs.concat()).unwrap();
        tables::write_estimates(&est_in, &estimates.concat()).unwrap();
        let scratch = merged.checkpoints();
        write_tables(&[runs_in], &[est_in], &merged, &scratch, &[]).unwrap();
        assert_eq!(tables_of(&merged), tables_of(&ordered));
    }

    #[test]
    fn tables_side_by_side_are_the_bytes_of_tables_one_after_the_other() {
        let tmp = tempfile::tempdir().unwrap();
        let source = run_dir(tmp.path(), "source");
        let batches = [batch(&source, 0, &[2, 0]), batch(&source, 1, &[1, 3])];
        let sources = Sources::read(&batches).unwrap();
        let written = |name: &str, together: bool| {
            let out = run_dir(tmp.path(), name);
            write_runs_and_estimates(&out, &sources, together).unwrap();
            [out.runs(), out.estimates()].map(|p| std::fs::read(p).unwrap())
        };
        assert_eq!(written("beside", true), written("apart", false));
    }

    #[test]
    fn the_error_of_runs_is_reported_first_when_the_tables_go_side_by_side() {
        let fail = |what: &str| TableError::NoInputs {
            output: PathBuf::from(what),
        };
        for together in [true, false] {
            let err: Result<(), _> =
                side_by_side(together, || Err(fail("runs")), || Err(fail("estimates")));
            assert!(err.unwrap_err().to_string().contains("`runs`"));
        }
        let err: Result<(), _> = side_by_side(true, || Ok(()), || Err(fail("estimates")));
        assert!(err.unwrap_err().to_string().contains("`estimates`"));
    }

    #[test]
    fn a_batch_damaged_after_the_scan_is_named_and_no_table_is_written() {
        let tmp = tempfile::tempdir().unwrap();
        let dir = run_dir(tmp.path(), "run");
        let batches = [batch(&dir, 0, &[0, 1]), batch(&dir, 1, &[2])];
        let BatchFiles::Records(path) = &batches[1].files else {
            unreachable!()
        };
        let mut bytes = std::fs::read(path).unwrap();
        bytes[20] ^= 4;
        std::fs::write(path, bytes).unwrap();
        let err = write_run_tables(&dir, &batches, &[])
            .unwrap_err()
            .to_string();
        assert!(
            err.contains("b-000001.batch") && err.contains("--resume"),
            "{err}"
        );
        assert!(!dir.runs().exists() && !dir.estimates().exists());
        // A unit in two batches (which a scan never leaves) is refused too.
        let twice = [batch(&dir, 2, &[0, 1]), batch(&dir, 3, &[1, 2])];
        let err = write_run_tables(&dir, &twice, &[]).unwrap_err().to_string();
        assert!(err.contains("seed 1) is in two checkpoints"), "{err}");
    }

    #[test]
    fn a_run_without_batches_has_tables_without_rows() {
        let tmp = tempfile::tempdir().unwrap();
        let dir = run_dir(tmp.path(), "run");
        write_run_tables(&dir, &[], &[]).unwrap();
        assert!(tables::read_runs(&dir.runs()).unwrap().is_empty());
        assert!(tables::read_estimates(&dir.estimates()).unwrap().is_empty());
        assert!(tables::read_summary(&dir.summary()).unwrap().is_empty());
    }
}
