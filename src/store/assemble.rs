//! The final tables of a run, assembled from partial files: the checkpoints of its units
//! (`fogcal run`) or the partial tables of its shards (`fogcal merge`), through the same code.
//!
//! Units are in key order ([`crate::engine::plan::units`]: grid point, then seed), each
//! checkpoint batch holds its units in that order and each unit's rows sorted
//! ([`crate::store::records::rows`]). Batches whose units do not interleave with any other's are
//! concatenated in the order of their units: no sort keys, which keeps polars' merge streaming
//! and the memory flat in the size of the sweep. Batches whose unit ranges overlap (units that
//! finished out of plan order on either side of a batch's write) are first merged with each
//! other into one scratch pair: their rows read, stably sorted by (`sigma_index`, `seed`) in
//! fogcal's own code (polars' sort, built at opt-level 0 in release, took 11 s for the soak's
//! 250 000 rows) and written again; the memory of that step is bounded by the group's rows.

use std::path::{Path, PathBuf};

use crate::store::checkpoint::Batch;
use crate::store::run_dir::{self, CheckpointFiles, RunDir};
use crate::store::tables::{self, PredictedRow, TableError};

/// Writes the tables of the run in `dir` from the checkpoint `batches` (complete, disjoint, in
/// any order). With no batch (every unit failed) the tables are written without rows, so that
/// they exist (and a shard's still merges with the others). The summary's prediction columns
/// come from `predictions` (computed by the caller: `crate::analysis::predict`).
pub fn write_run_tables(
    dir: &RunDir,
    batches: &[Batch],
    predictions: &[PredictedRow],
) -> Result<(), TableError> {
    let scratch = dir.checkpoints();
    let empty = dir.empty_checkpoint();
    let mut sorted = Vec::new();
    let files = if batches.is_empty() {
        tables::write_runs(&empty.runs, &[])?;
        tables::write_estimates(&empty.estimates, &[])?;
        vec![empty.clone()]
    } else {
        in_unit_order(batches, &scratch, &mut sorted)?
    };
    let (runs, estimates): (Vec<PathBuf>, Vec<PathBuf>) =
        files.into_iter().map(|f| (f.runs, f.estimates)).unzip();
    let written = write_tables(&runs, &estimates, dir, &scratch, predictions);
    for f in sorted.iter().chain([&empty]) {
        let _ = std::fs::remove_file(&f.runs);
        let _ = std::fs::remove_file(&f.estimates);
    }
    written
}

/// Files whose concatenation, in the order returned, holds the rows of `batches` in unit order:
/// each group of batches with overlapping unit ranges merged (sorted by unit) into a pair of
/// scratch files (listed in `sorted`, for removal), every other batch as it is.
fn in_unit_order(
    batches: &[Batch],
    scratch: &Path,
    sorted: &mut Vec<CheckpointFiles>,
) -> Result<Vec<CheckpointFiles>, TableError> {
    let range = |b: &Batch| {
        let key = |u: &crate::model::experiment::UnitNoise| (u.sigma_index, u.seed);
        (key(&b.units[0]), key(&b.units[b.units.len() - 1]))
    };
    let mut order: Vec<&Batch> = batches.iter().collect();
    order.sort_by_key(|b| range(b));
    let mut groups: Vec<Vec<&Batch>> = Vec::new();
    let mut group_end = None;
    for b in order {
        let (first, last) = range(b);
        match (groups.last_mut(), group_end) {
            (Some(group), Some(end)) if first <= end => {
                group.push(b);
                group_end = Some(last.max(end));
            }
            _ => {
                groups.push(vec![b]);
                group_end = Some(last);
            }
        }
    }
    let mut files = Vec::with_capacity(groups.len());
    for group in groups {
        if let [single] = group[..] {
            files.push(single.files.clone());
            continue;
        }
        let merged = run_dir::sorted_group_files(scratch, sorted.len());
        sorted.push(merged.clone());
        // Stable sorts: each unit's rows keep their order (the tables' keys within the unit).
        let mut runs = Vec::new();
        for b in &group {
            runs.extend(tables::read_runs(&b.files.runs)?);
        }
        runs.sort_by_key(|r| (r.sigma_index, r.seed));
        tables::write_runs(&merged.runs, &runs)?;
        drop(runs);
        let mut estimates = Vec::new();
        for b in &group {
            estimates.extend(tables::read_estimates(&b.files.estimates)?);
        }
        estimates.sort_by_key(|r| (r.sigma_index, r.seed));
        tables::write_estimates(&merged.estimates, &estimates)?;
        files.push(merged);
    }
    Ok(files)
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
    merge_in_stages(runs_in, &out.runs(), scratch, "runs")?;
    merge_in_stages(est_in, &out.estimates(), scratch, "estimates")?;
    // write_summary goes through polars' in-memory ParquetWriter, which stores the string columns
    // as Utf8View (pyarrow's `string_view`, which pyarrow cannot compare or filter: `filters=`
    // on `method` fails); the streaming sink of merge_parquet stores LargeUtf8, as for runs and
    // estimates. So the summary is written next to the checkpoints and copied through it.
    let summary_tmp = run_dir::summary_scratch_file(scratch);
    tables::write_summary_with_predictions(&out.estimates(), &summary_tmp, predictions)?;
    let copied = tables::merge_parquet(std::slice::from_ref(&summary_tmp), &out.summary(), &[]);
    let _ = std::fs::remove_file(&summary_tmp);
    copied
}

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
}
