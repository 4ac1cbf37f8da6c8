//! What keeps `fogcal merge` from merging: every problem of `DIR/shards/`, each naming its
//! folder and what to do, and the error that lists them all.

use std::path::PathBuf;

use crate::config::ConfigError;
use crate::store::error::StoreError;
use crate::store::run_dir::SHARD_MANIFEST;
use crate::store::shard::{SHARD_FORMAT, Shard, TableFile};

/// Why `fogcal merge` wrote nothing.
#[derive(Debug, thiserror::Error)]
pub enum MergeError {
    /// `DIR/shards/` cannot be read.
    #[error("cannot read {}: {source}; run the shards first (`fogcal run SWEEP --shard I/N --out {}`)", shards_dir.display(), dir.display())]
    NoShardsFolder {
        /// The merge's folder `DIR`.
        dir: PathBuf,
        /// `DIR/shards/`.
        shards_dir: PathBuf,
        /// The cause.
        #[source]
        source: std::io::Error,
    },

    /// `DIR/shards/` holds no folder.
    #[error("{} holds no shard folders: run the shards first (`fogcal run SWEEP --shard I/N --out {}`)", shards_dir.display(), dir.display())]
    NoShards {
        /// The merge's folder `DIR`.
        dir: PathBuf,
        /// `DIR/shards/`.
        shards_dir: PathBuf,
    },

    /// The shards cannot be merged: every problem.
    #[error("cannot merge {}: {} problem{}, nothing written:\n  {}", shards_dir.display(), problems.len(),
        if problems.len() == 1 { "" } else { "s" },
        problems.iter().map(ToString::to_string).collect::<Vec<_>>().join("\n  "))]
    Refused {
        /// `DIR/shards/`.
        shards_dir: PathBuf,
        /// Every problem found, in folder order.
        problems: Vec<MergeProblem>,
    },

    /// The checks passed, but the merged tables could not be written.
    #[error(transparent)]
    Store(#[from] StoreError),
}

/// One problem of `DIR/shards/`.
#[derive(Debug, thiserror::Error)]
pub enum MergeProblem {
    /// A shard folder without `shard.json`.
    #[error(
        "shards/{folder}: incomplete (no {SHARD_MANIFEST}): shard {shard} has not finished (still running, failed or interrupted); rerun it with `fogcal run SWEEP --shard {shard} --out DIR --resume`"
    )]
    Incomplete {
        /// The folder's name.
        folder: String,
        /// Its shard.
        shard: Shard,
    },

    /// A folder that is not named as a shard and holds no `shard.json`.
    #[error(
        "shards/{folder}: not a shard folder (expected a folder I-of-N holding {SHARD_MANIFEST}): move it out of shards/"
    )]
    NotAShard {
        /// The folder's name.
        folder: String,
    },

    /// A shard folder whose content is damaged.
    #[error("shards/{folder}: corrupt: {why}")]
    Corrupt {
        /// The folder's name.
        folder: String,
        /// What is damaged.
        why: Box<Corruption>,
    },

    /// A folder whose `shard.json` is that of another folder's shard.
    #[error(
        "shards/{folder}: duplicated: its {SHARD_MANIFEST} is that of shard {claimed} (a copied or renamed shard folder): remove it"
    )]
    Duplicated {
        /// The folder's name.
        folder: String,
        /// The folder name of the shard its `shard.json` describes.
        claimed: String,
    },

    /// Complete shards of a sweep or sharding other than the majority's.
    #[error("shards/{folder}: foreign: {why}; move it out of {}", shards_dir.display())]
    Foreign {
        /// The folder's name.
        folder: String,
        /// How it differs.
        why: Box<Foreignness>,
        /// `DIR/shards/`.
        shards_dir: PathBuf,
    },

    /// Sets of complete shards of different sweeps or shardings, none larger than the others.
    #[error("mixed: complete shards of {} different sweeps or shardings, none with more shards than the others ({}): keep one set in {}",
        sets.len(), sets.iter().map(ToString::to_string).collect::<Vec<_>>().join("; "), shards_dir.display())]
    Mixed {
        /// The sets.
        sets: Vec<ShardSet>,
        /// `DIR/shards/`.
        shards_dir: PathBuf,
    },

    /// A shard of the sweep that has no folder.
    #[error("shards/{}: missing: shard {shard} has not run (`fogcal run SWEEP --shard {shard} --out {}`)", shard.folder_name(), dir.display())]
    Missing {
        /// The shard.
        shard: Shard,
        /// The merge's folder `DIR`.
        dir: PathBuf,
    },

    /// The configuration recorded in the first shard does not validate.
    #[error("{origin}: corrupt: its configuration: {error}")]
    Configuration {
        /// `shards/I-of-N/shard.json`.
        origin: String,
        /// Why it does not validate.
        error: ConfigError,
    },

    /// `DIR` holds an unsharded run of another configuration.
    #[error("{}: holds a run of another configuration: merge into its own folder", stamp.display())]
    OtherRun {
        /// Its `sweep.json`.
        stamp: PathBuf,
    },
}

/// What is damaged in a shard folder.
#[derive(Debug, thiserror::Error)]
pub enum Corruption {
    /// `shard.json` does not read.
    #[error("{0}; rerun the shard with --force")]
    Manifest(StoreError),
    /// `shard.json` of another format version.
    #[error(
        "{SHARD_MANIFEST} format {found} (this fogcal reads {SHARD_FORMAT}): rerun the shard with this fogcal"
    )]
    Format {
        /// Its version.
        found: u32,
    },
    /// The recorded configuration does not have the recorded hash.
    #[error("the configuration in {SHARD_MANIFEST} does not have its recorded hash {recorded}")]
    ConfigHash {
        /// The recorded hash.
        recorded: String,
    },
    /// `shard.json` lists other tables than a shard's.
    #[error("{SHARD_MANIFEST} lists tables {listed:?}, expected {expected:?}")]
    TableList {
        /// The tables listed.
        listed: Vec<String>,
        /// A shard's tables.
        expected: Vec<String>,
    },
    /// A partial table changed after the shard finished.
    #[error("{} has changed since the shard finished ({} bytes, blake3 {}; recorded {} bytes, blake3 {}): rerun the shard with --force",
        now.name, now.bytes, now.blake3, recorded.bytes, recorded.blake3)]
    TableChanged {
        /// The table now.
        now: TableFile,
        /// As recorded.
        recorded: TableFile,
    },
    /// A partial table cannot be read.
    #[error("{0}; rerun the shard with --force")]
    TableUnreadable(StoreError),
    /// The run manifest's times do not parse.
    #[error("start_time {start:?} / end_time {end:?} are not RFC 3339 times")]
    Times {
        /// `start_time`.
        start: String,
        /// `end_time`.
        end: String,
    },
    /// The shard holds other units than its block of the sweep.
    #[error("holds units {}..{} of {} ({} keys), but shard {} of this sweep is units {}..{} of {}",
        held.start, held.end, held_of, keys, shard, planned.start, planned.end, planned_of)]
    Units {
        /// The shard.
        shard: Shard,
        /// The positions it records.
        held: std::ops::Range<usize>,
        /// The sweep size it records.
        held_of: usize,
        /// The number of unit keys it records.
        keys: usize,
        /// Its block of the sweep as planned again.
        planned: std::ops::Range<usize>,
        /// The sweep size as planned again.
        planned_of: usize,
    },
}

/// How a complete shard differs from the shards merged.
#[derive(Debug, Clone, thiserror::Error)]
pub enum Foreignness {
    /// Another configuration.
    #[error(
        "a run of another configuration (sweep {sweep:?}, hash {}) than the {target_shards} shards of sweep {target_sweep:?} (hash {})",
        short(hash),
        short(target_hash)
    )]
    Configuration {
        /// Its sweep.
        sweep: String,
        /// Its configuration hash.
        hash: String,
        /// Complete shards of the sweep merged.
        target_shards: usize,
        /// The sweep merged.
        target_sweep: String,
        /// Its hash.
        target_hash: String,
    },
    /// The same sweep, split into another number of shards.
    #[error(
        "the same sweep split into {count} shards, not {target_count} like the other {target_shards} shards"
    )]
    Sharding {
        /// Its number of shards.
        count: usize,
        /// The number of shards merged.
        target_count: usize,
        /// Complete shards of the sharding merged.
        target_shards: usize,
    },
}

/// A set of complete shards of one sweep and sharding.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct ShardSet {
    /// The sweep's name.
    pub sweep: String,
    /// Its configuration hash.
    pub hash: String,
    /// Its number of shards.
    pub count: usize,
    /// The folder names of its complete shards.
    pub folders: Vec<String>,
}

impl std::fmt::Display for ShardSet {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "sweep {:?} (hash {}) in {} shards: {}",
            self.sweep,
            short(&self.hash),
            self.count,
            self.folders.join(", ")
        )
    }
}

/// The first 12 hex digits of a hash, for messages.
fn short(hash: &str) -> &str {
    &hash[..hash.len().min(12)]
}
