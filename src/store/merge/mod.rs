//! `fogcal merge DIR`: the shards of `DIR/shards/` into the tables of a single-machine run.
//!
//! Everything is checked before anything is written (`check`): every folder under
//! `DIR/shards/` (hidden entries aside) must be a complete shard (`shard.json`, see
//! [`crate::store::shard::ShardManifest`]) named `I-of-N`; all of one configuration hash and one
//! N; shards 0..N-1 all present; each holding exactly the units of its block of the planned unit
//! list (planned again from the configuration recorded in `shard.json`); each partial table with
//! the size and blake3 hash recorded when the shard finished. Every problem is named (a missing,
//! incomplete, duplicated, foreign or corrupt shard: [`MergeProblem`]), and then nothing is
//! written.
//!
//! The tables are then the shards' partial tables concatenated in shard order (the row order of
//! a single-machine run, see [`crate::store::shard`]), written through the same code as `fogcal
//! run`'s ([`crate::store::assemble::write_tables`]) into a staging folder
//! `DIR/shards/.merge-<pid>/` and renamed into `DIR`; `manifest.json` (an earlier one removed
//! first) is written last, so a present manifest always describes the tables beside it.
//!
//! The merged manifest ([`Manifest`] with `shards`) sums the shards' work: counts summed,
//! `threads` the largest of the shards, `start_time`/`end_time` the earliest start and the latest
//! end, `wall_time_s` the time between them; failed units in planned order.

mod check;
mod problem;

pub use problem::{Corruption, Foreignness, MergeError, MergeProblem, ShardSet};

use std::path::PathBuf;
use std::time::SystemTime;

use check::{Good, time};

use crate::config::Config;
use crate::store::assemble::write_tables;
use crate::store::error::StoreError;
use crate::store::lock::{LockOwner, RunLock, Takeover};
use crate::store::manifest::{
    ASSIGNMENT, FailedUnit, Manifest, MemorySample, ShardProvenance, ShardRecord, Work, rfc3339,
};
use crate::store::run_dir::{RunDir, SHARDS, TABLES};
use crate::store::shard::{SHARD_TABLES, Shard};
use crate::store::tables::PredictedRow;

/// What a merge wrote.
#[derive(Debug)]
pub struct MergeReport {
    /// The merged run's manifest (with `shards`).
    pub manifest: Manifest,
    /// Notes for the user (shards built by different fogcal versions, ...).
    pub warnings: Vec<String>,
    /// The stale lock of `DIR` the merge took over, if any.
    pub taken_over: Option<Takeover>,
}

/// Checks `dir/shards/` and, when every check passes, writes the merged tables into `dir`, as
/// `me` (the lock's owner). `sample_memory` is called once the tables are written: the samples
/// of the merge's own memory for the manifest. `predictions` gives the summary's prediction
/// columns for the shards' configuration (`crate::analysis::predict`, above this layer).
pub fn merge(
    dir: &RunDir,
    me: &LockOwner,
    predictions: impl FnOnce(&Config) -> Vec<PredictedRow>,
    sample_memory: impl FnOnce() -> Vec<MemorySample>,
) -> Result<MergeReport, MergeError> {
    let names = shard_folders(dir)?;
    let checked = check::check(dir, &names)?;
    let warnings = version_warnings(&checked.good);
    let mut manifest = merged_manifest(&checked.cfg, &checked.good);
    let lock = RunLock::acquire(dir, me)?;
    let predictions = predictions(&checked.cfg);
    write_merged(
        dir,
        &checked.good,
        &predictions,
        &mut manifest,
        sample_memory,
    )?;
    Ok(MergeReport {
        manifest,
        warnings,
        taken_over: lock.taken_over().cloned(),
    })
}

/// The folders of `dir/shards/` (hidden entries aside), in shard order (others after them).
fn shard_folders(dir: &RunDir) -> Result<Vec<String>, MergeError> {
    let shards_dir = dir.shards();
    let entries = std::fs::read_dir(&shards_dir).map_err(|source| MergeError::NoShardsFolder {
        dir: dir.root().to_path_buf(),
        shards_dir: shards_dir.clone(),
        source,
    })?;
    let mut names: Vec<String> = entries
        .flatten()
        .filter(|e| e.path().is_dir())
        .map(|e| e.file_name().to_string_lossy().into_owned())
        .filter(|n| !n.starts_with('.'))
        .collect();
    names.sort_by_key(|n| (Shard::from_folder_name(n), n.clone()));
    if names.is_empty() {
        return Err(MergeError::NoShards {
            dir: dir.root().to_path_buf(),
            shards_dir,
        });
    }
    Ok(names)
}

/// A note for every shard computed by another fogcal version or commit than the first.
fn version_warnings(good: &[Good]) -> Vec<String> {
    let first = &good[0];
    let version = |g: &Good| {
        (
            g.manifest.run.fogcal_version.clone(),
            g.manifest.run.git_commit.clone(),
        )
    };
    good[1..]
        .iter()
        .filter(|g| version(g) != version(first))
        .map(|g| {
            format!(
                "shards/{} was computed by fogcal {} ({}), shards/{} by {} ({})",
                g.folder,
                g.manifest.run.fogcal_version,
                g.manifest.run.git_commit,
                first.folder,
                first.manifest.run.fogcal_version,
                first.manifest.run.git_commit
            )
        })
        .collect()
}

/// The manifest of the merged run (its memory is sampled once the tables are written).
fn merged_manifest(cfg: &Config, good: &[Good]) -> Manifest {
    let runs = || good.iter().map(|g| &g.manifest.run);
    let at = |t: &String| (t.clone(), time(t).expect("checked: an RFC 3339 time"));
    let (start_time, start) = runs()
        .map(|r| at(&r.start_time))
        .min_by_key(|(_, t)| *t)
        .expect("shards");
    let (end_time, end) = runs()
        .map(|r| at(&r.end_time))
        .max_by_key(|(_, t)| *t)
        .expect("shards");
    // In the planned order (a run lists them in the order they finished).
    let mut failed_units: Vec<FailedUnit> = runs().flat_map(|r| r.failed_units.clone()).collect();
    failed_units.sort_by_key(|f| (f.sigma_index, f.seed));
    let first = &good[0].manifest;
    let work = Work {
        threads: runs().map(|r| r.threads).max().unwrap_or(0),
        simd_lanes: runs().map(|r| r.simd_lanes).max().unwrap_or(0),
        units_total: first.sweep_units,
        units_resumed: runs().map(|r| r.units_resumed).sum(),
        units_run: runs().map(|r| r.units_run).sum(),
        failed_units,
        tasks_total: runs().map(|r| r.tasks_total).sum(),
        tasks_run: runs().map(|r| r.tasks_run).sum(),
        orientations: first.run.orientations,
        passes: first.run.passes,
        steps_per_orientation_run: first.run.steps_per_orientation_run,
        steps_simulated: runs().map(|r| r.steps_simulated).sum(),
        start_time,
        end_time,
        wall_time_s: end.duration_since(start).map_or(0.0, |d| d.as_secs_f64()),
        memory: Vec::new(),
    };
    let mut manifest = Manifest::new(cfg, work);
    manifest.shards = Some(ShardProvenance {
        count: good.len(),
        assignment: ASSIGNMENT.to_string(),
        merged_at: rfc3339(SystemTime::now()),
        shards: good.iter().map(shard_record).collect(),
    });
    manifest
}

fn shard_record(g: &Good) -> ShardRecord {
    let m = &g.manifest;
    ShardRecord {
        index: m.shard_index,
        folder: format!("{SHARDS}/{}", g.folder),
        unit_start: m.unit_start,
        unit_end: m.unit_end,
        host: m.host.clone(),
        slurm_job_id: m.slurm_job_id.clone(),
        slurm_array_job_id: m.slurm_array_job_id.clone(),
        slurm_array_task_id: m.slurm_array_task_id.clone(),
        fogcal_version: m.run.fogcal_version.clone(),
        git_commit: m.run.git_commit.clone(),
        threads: m.run.threads,
        simd_lanes: m.run.simd_lanes,
        start_time: m.run.start_time.clone(),
        end_time: m.run.end_time.clone(),
        wall_time_s: m.run.wall_time_s,
        units_failed: m.run.failed_units.len(),
        tables: m.tables.clone(),
    }
}

/// Writes the tables into the staging folder, renames them into `dir`, and writes the manifest
/// last (an earlier one removed first). The staging folder is removed however this ends.
fn write_merged(
    dir: &RunDir,
    good: &[Good],
    predictions: &[PredictedRow],
    manifest: &mut Manifest,
    sample_memory: impl FnOnce() -> Vec<MemorySample>,
) -> Result<(), StoreError> {
    let staging = RunDir::new(dir.merge_staging(std::process::id()));
    remove_stale_staging(dir);
    let scratch = staging.root().join("scratch");
    std::fs::create_dir_all(&scratch).map_err(StoreError::io("create", &scratch))?;
    let written = (|| -> Result<(), StoreError> {
        let inputs = |table: &str| -> Vec<PathBuf> {
            good.iter()
                .map(|g| dir.shards().join(&g.folder).join(table))
                .collect()
        };
        let [runs, estimates] = SHARD_TABLES;
        write_tables(
            &inputs(runs),
            &inputs(estimates),
            &staging,
            &scratch,
            predictions,
        )?;
        manifest.memory = sample_memory();
        let manifest_path = dir.manifest();
        if manifest_path.exists() {
            std::fs::remove_file(&manifest_path)
                .map_err(StoreError::io("remove", &manifest_path))?;
        }
        for name in TABLES {
            let (from, to) = (staging.root().join(name), dir.root().join(name));
            std::fs::rename(&from, &to).map_err(StoreError::io("move into place", &to))?;
        }
        manifest.write(dir)
    })();
    let _ = std::fs::remove_dir_all(staging.root());
    written
}

/// Removes the staging folders of merges whose process no longer runs (or of this process).
/// Under the lock of `dir`, so no other merge writes into `dir/shards/` meanwhile.
fn remove_stale_staging(dir: &RunDir) {
    let Ok(entries) = std::fs::read_dir(dir.shards()) else {
        return;
    };
    for e in entries.flatten() {
        let name = e.file_name().to_string_lossy().into_owned();
        if let Some(pid) = RunDir::merge_staging_pid(&name)
            && (pid == std::process::id()
                || !std::path::Path::new(&format!("/proc/{pid}")).exists())
        {
            let _ = std::fs::remove_dir_all(e.path());
        }
    }
}
