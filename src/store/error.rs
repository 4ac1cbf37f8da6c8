//! The error type of the store: what can go wrong with the files of an output folder. Every
//! variant names the path involved and says what to do.

use std::path::{Path, PathBuf};

use crate::store::lock::LockOwner;
use crate::store::tables::TableError;

/// A file of an output folder could not be written, read or used.
#[derive(Debug, thiserror::Error)]
pub enum StoreError {
    /// A file-system operation failed.
    #[error("cannot {action} {}: {source}; check that the folder exists and is writable and that the disk is not full", path.display())]
    Io {
        /// What was being done: `create`, `read`, `remove`, ...
        action: &'static str,
        /// The file or folder.
        path: PathBuf,
        /// The cause.
        #[source]
        source: std::io::Error,
    },

    /// A table could not be written, read or merged.
    #[error(transparent)]
    Table(#[from] TableError),

    /// A unit's checkpoint could not be written.
    #[error("cannot write a checkpoint: {0}")]
    Checkpoint(#[source] TableError),

    /// The output folder holds files already, and neither `--resume` nor `--force` was given.
    #[error("output folder {} already exists: use --resume to finish that run, --force to overwrite it, or --out to choose another folder", dir.display())]
    RunExists {
        /// The output folder.
        dir: PathBuf,
    },

    /// `--resume` into a folder that holds no run.
    #[error("{} holds no sweep.json of a fogcal run: cannot resume there; give the folder of an interrupted run, or run without --resume", dir.display())]
    NotARun {
        /// The output folder.
        dir: PathBuf,
    },

    /// `--resume` with another configuration than the run in the folder.
    #[error("{} holds a run of another configuration (hash {found} vs {expected} for sweep {sweep:?}): resume it with its own sweep file, or use --force to overwrite", dir.display())]
    OtherConfiguration {
        /// The output folder.
        dir: PathBuf,
        /// The configuration hash in its `sweep.json`.
        found: String,
        /// The hash of the configuration given.
        expected: String,
        /// The name of the sweep given.
        sweep: String,
    },

    /// Another run holds the folder's lock.
    #[error("another fogcal run ({}) is writing to {}: wait for it to finish, or use another --out folder (its lock was refreshed {refreshed_s_ago} s ago; a lock unrefreshed for {stale_after_s} s is taken over)",
        owner.as_ref().map_or("unknown: its fogcal.lock is unreadable".to_string(), |o| format!("pid {} on host {}", o.pid, o.host)),
        dir.display())]
    Locked {
        /// The output folder.
        dir: PathBuf,
        /// The holder, if its lock file could be read.
        owner: Option<LockOwner>,
        /// Seconds since the holder last refreshed the lock.
        refreshed_s_ago: u64,
        /// After how many seconds an unrefreshed lock is taken over.
        stale_after_s: u64,
    },

    /// The lock was taken over, released and taken again by others, repeatedly.
    #[error("cannot take the lock {}: it keeps reappearing (other runs are starting in this folder): wait for them, or use another --out folder", path.display())]
    LockContended {
        /// The lock file.
        path: PathBuf,
    },

    /// A run folder has no readable `manifest.json`: the run has not finished.
    #[error("cannot read {}: {source}; give the output folder of a finished run (`fogcal run` writes manifest.json when the sweep completes)", path.display())]
    ManifestUnreadable {
        /// The manifest.
        path: PathBuf,
        /// The cause.
        #[source]
        source: std::io::Error,
    },

    /// A `manifest.json` that is not one of this fogcal.
    #[error("{} is not valid ({source}): it was not written by this version of fogcal: regenerate the run", path.display())]
    ManifestInvalid {
        /// The manifest.
        path: PathBuf,
        /// The cause.
        #[source]
        source: serde_json::Error,
    },

    /// A shard folder has no readable `shard.json`.
    #[error("cannot read {}: {source}", path.display())]
    ShardManifestUnreadable {
        /// The shard manifest.
        path: PathBuf,
        /// The cause.
        #[source]
        source: std::io::Error,
    },

    /// A `shard.json` that does not parse.
    #[error("{} is not valid: {source}", path.display())]
    ShardManifestInvalid {
        /// The shard manifest.
        path: PathBuf,
        /// The cause.
        #[source]
        source: serde_json::Error,
    },
}

impl StoreError {
    /// A constructor of [`StoreError::Io`] for `map_err`.
    pub fn io(action: &'static str, path: &Path) -> impl FnOnce(std::io::Error) -> Self {
        let path = path.to_path_buf();
        move |source| Self::Io {
            action,
            path,
            source,
        }
    }
}
