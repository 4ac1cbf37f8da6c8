//! Shards: one sweep split over several processes or machines (a Slurm job array), and merged.
//!
//! **Assignment.** The sweep's units are those of [`crate::engine::plan::units`], in its order;
//! the unit list depends on the configuration only. Shard `I` of `N` gets the contiguous block of
//! positions `[floor(I U / N), floor((I + 1) U / N))` of that list (U units): blocks differ in size
//! by at most one unit, do not depend on the thread count or on what the units hold (only on
//! their number and order), and, concatenated in shard order, give the planned list back. So the
//! merged tables are the shards' partial tables concatenated in shard order, which is exactly the
//! row order of a single-machine run. `N` may not exceed U (no empty shards).
//!
//! **Layout** inside the output folder `OUT` of the sweep ([`RunDir::shard`]):
//!
//! ```text
//! shards/I-of-N/               a complete run folder of the shard's units:
//!     sweep.json, checkpoints/, runs.parquet, estimates.parquet, summary.parquet, manifest.json
//!     fogcal.lock              while the shard runs (one lock per shard: shards run concurrently)
//!     shard.json               written last: the shard is complete (ShardManifest)
//! runs.parquet, estimates.parquet, summary.parquet, manifest.json    written by `fogcal merge`
//! ```
//!
//! A shard is an ordinary run of a sub-list of units, so it checkpoints, resumes (`--resume`),
//! and reruns failed units (`--only`) as `fogcal run` does. A shard whose `shard.json` is present,
//! of the same configuration and without failed units is complete and is skipped. Running a
//! shard is the application's (`crate::app::commands::run`); this module owns its files.

use serde::{Deserialize, Serialize};

use crate::config::Config;
use crate::model::experiment::UnitNoise;
use crate::store::checkpoint::unit_key;
use crate::store::error::StoreError;
use crate::store::identity::ConfigIdentity;
use crate::store::manifest::Manifest;
use crate::store::run_dir::{ESTIMATES, RUNS, RunDir};
use crate::store::tables::write_bytes_atomic;

/// Shard `index` of `count` (0-based, as Slurm numbers the tasks of `--array=0-(count-1)`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct Shard {
    /// Its index, `0..count`.
    pub index: usize,
    /// The number of shards.
    pub count: usize,
}

/// A shard that cannot be.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum ShardError {
    /// Zero shards.
    #[error("the number of shards must be at least 1")]
    NoShards,
    /// An index of no shard.
    #[error("shard index {index} is out of range for {count} shards (0..={})", count - 1)]
    OutOfRange {
        /// The index given.
        index: usize,
        /// The number of shards.
        count: usize,
    },
}

impl Shard {
    /// A shard, checked: `count >= 1` and `index < count`.
    pub fn new(index: usize, count: usize) -> Result<Self, ShardError> {
        if count == 0 {
            return Err(ShardError::NoShards);
        }
        if index >= count {
            return Err(ShardError::OutOfRange { index, count });
        }
        Ok(Self { index, count })
    }

    /// The folder name under `OUT/shards/`: `I-of-N`.
    pub fn folder_name(&self) -> String {
        format!("{}-of-{}", self.index, self.count)
    }

    /// Parses a folder name `I-of-N` (only the canonical spelling).
    pub fn from_folder_name(name: &str) -> Option<Self> {
        let (i, n) = name.split_once("-of-")?;
        Self::new(i.parse().ok()?, n.parse().ok()?)
            .ok()
            .filter(|s| s.folder_name() == name)
    }

    /// Positions `[start, end)` of this shard's units in a planned unit list of `total` units.
    pub fn block(&self, total: usize) -> std::ops::Range<usize> {
        // u128: no overflow of index * total for any usize inputs.
        let at = |i: usize| ((i as u128 * total as u128) / self.count as u128) as usize;
        at(self.index)..at(self.index + 1)
    }

    /// This shard's units of the planned list `units` (in its order).
    pub fn units<T: Clone>(&self, units: &[T]) -> Vec<T> {
        units[self.block(units.len())].to_vec()
    }
}

impl std::fmt::Display for Shard {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{}/{}", self.index, self.count)
    }
}

/// The format version of `shard.json`.
pub const SHARD_FORMAT: u32 = 1;

/// Where a shard ran, as the caller resolved it (host name, Slurm's job variables).
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct ShardOrigin {
    /// The host name.
    pub host: String,
    /// `SLURM_JOB_ID`.
    pub slurm_job_id: Option<String>,
    /// `SLURM_ARRAY_JOB_ID`.
    pub slurm_array_job_id: Option<String>,
    /// `SLURM_ARRAY_TASK_ID`.
    pub slurm_array_task_id: Option<String>,
}

/// `shard.json`: what a complete shard holds, for `fogcal merge` to check.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ShardManifest {
    /// [`SHARD_FORMAT`].
    pub format: u32,
    /// The sweep's name.
    pub sweep: String,
    /// blake3 of `config_toml`.
    pub config_hash: String,
    /// The resolved configuration: merge plans the sweep's units from it, without the sweep
    /// file.
    pub config_toml: String,
    /// The shard's index.
    pub shard_index: usize,
    /// The number of shards.
    pub shard_count: usize,
    /// Units of the whole sweep.
    pub sweep_units: usize,
    /// Position of the shard's first unit in the planned unit list.
    pub unit_start: usize,
    /// One past its last unit.
    pub unit_end: usize,
    /// The shard's units, [`unit_key`]s in planned order.
    pub units: Vec<String>,
    /// The partial tables, with their sizes and blake3 hashes (a changed file is corrupt).
    pub tables: Vec<TableFile>,
    /// The host it ran on.
    pub host: String,
    /// `SLURM_JOB_ID`.
    pub slurm_job_id: Option<String>,
    /// `SLURM_ARRAY_JOB_ID`.
    pub slurm_array_job_id: Option<String>,
    /// `SLURM_ARRAY_TASK_ID`.
    pub slurm_array_task_id: Option<String>,
    /// The shard's own `manifest.json` (the manifest of a run of its units).
    pub run: Manifest,
}

/// One partial table of a shard.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct TableFile {
    /// Its file name.
    pub name: String,
    /// Its size.
    pub bytes: u64,
    /// The blake3 hash of its content, hex.
    pub blake3: String,
}

/// The partial tables a shard hands to merge (the summary is recomputed from the estimates).
pub const SHARD_TABLES: [&str; 2] = [RUNS, ESTIMATES];

/// The size and blake3 hash of the file `name` in `dir`.
pub fn table_file(dir: &RunDir, name: &str) -> Result<TableFile, StoreError> {
    let path = dir.root().join(name);
    let bytes = std::fs::read(&path).map_err(StoreError::io("read", &path))?;
    Ok(TableFile {
        name: name.to_string(),
        bytes: bytes.len() as u64,
        blake3: blake3::hash(&bytes).to_hex().to_string(),
    })
}

impl ShardManifest {
    /// The manifest of `shard` of the sweep `cfg`, whose planned unit list is `planned`,
    /// complete in `dir` with the run manifest `run`, run at `origin`.
    pub fn new(
        cfg: &Config,
        shard: Shard,
        planned: &[UnitNoise],
        dir: &RunDir,
        run: Manifest,
        origin: ShardOrigin,
    ) -> Result<Self, StoreError> {
        let identity = ConfigIdentity::of(cfg);
        let block = shard.block(planned.len());
        let tables = SHARD_TABLES
            .iter()
            .map(|name| table_file(dir, name))
            .collect::<Result<Vec<_>, _>>()?;
        Ok(Self {
            format: SHARD_FORMAT,
            sweep: cfg.name.clone(),
            config_hash: identity.hash,
            config_toml: identity.toml,
            shard_index: shard.index,
            shard_count: shard.count,
            sweep_units: planned.len(),
            unit_start: block.start,
            unit_end: block.end,
            units: planned[block].iter().map(|u| unit_key(cfg, u)).collect(),
            tables,
            host: origin.host,
            slurm_job_id: origin.slurm_job_id,
            slurm_array_job_id: origin.slurm_array_job_id,
            slurm_array_task_id: origin.slurm_array_task_id,
            run,
        })
    }

    /// Reads `shard.json` of the shard folder `dir`.
    pub fn read(dir: &RunDir) -> Result<Self, StoreError> {
        let path = dir.shard_manifest();
        let bytes = std::fs::read(&path).map_err(|source| StoreError::ShardManifestUnreadable {
            path: path.clone(),
            source,
        })?;
        serde_json::from_slice(&bytes)
            .map_err(|source| StoreError::ShardManifestInvalid { path, source })
    }

    /// Writes `shard.json` into the shard folder `dir`, atomically: the shard is complete.
    pub fn write(&self, dir: &RunDir) -> Result<(), StoreError> {
        let bytes = serde_json::to_vec_pretty(self).expect("a shard manifest serialises");
        Ok(write_bytes_atomic(&dir.shard_manifest(), &bytes)?)
    }

    /// The shard it describes.
    pub fn shard(&self) -> Shard {
        Shard {
            index: self.shard_index,
            count: self.shard_count,
        }
    }
}

/// Whether `shard` of the configuration `identity` is complete in `dir`: its `shard.json` is of
/// that configuration and shard, lists no failed unit, and its tables are unchanged.
pub fn is_complete(dir: &RunDir, shard: Shard, identity: &ConfigIdentity) -> bool {
    let Ok(m) = ShardManifest::read(dir) else {
        return false;
    };
    m.config_hash == identity.hash
        && m.shard() == shard
        && m.run.units_failed == 0
        && m.tables
            .iter()
            .all(|t| table_file(dir, &t.name).is_ok_and(|now| now == *t))
}

/// Removes the `shard.json` of `dir`, if any: the shard is not complete until it is rewritten.
pub fn mark_incomplete(dir: &RunDir) -> Result<(), StoreError> {
    let path = dir.shard_manifest();
    if path.exists() {
        std::fs::remove_file(&path).map_err(StoreError::io("remove", &path))?;
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn blocks_partition_the_list_in_order_and_are_balanced() {
        for total in 1..=40usize {
            for count in 1..=total {
                let list: Vec<usize> = (0..total).collect();
                let mut joined = Vec::new();
                let mut sizes = Vec::new();
                for index in 0..count {
                    let part = Shard::new(index, count).unwrap().units(&list);
                    sizes.push(part.len());
                    joined.extend(part);
                }
                assert_eq!(joined, list, "total {total}, {count} shards");
                let (lo, hi) = (sizes.iter().min().unwrap(), sizes.iter().max().unwrap());
                assert!(hi - lo <= 1 && *lo >= 1, "sizes {sizes:?}");
            }
        }
    }

    #[test]
    fn folder_names_parse_back_only_when_canonical() {
        assert_eq!(Shard::from_folder_name("3-of-7"), Shard::new(3, 7).ok());
        assert_eq!(Shard::from_folder_name("7-of-7"), None);
        assert_eq!(Shard::from_folder_name("03-of-7"), None);
        assert_eq!(Shard::from_folder_name("x"), None);
        assert_eq!(
            Shard::new(3, 3).unwrap_err().to_string(),
            "shard index 3 is out of range for 3 shards (0..=2)"
        );
        assert_eq!(Shard::new(0, 0), Err(ShardError::NoShards));
    }
}
