//! Opening an output folder for a run: refuse a folder that holds another run unless resuming
//! it or overwriting it (`--resume`, `--force`), create `checkpoints/`, remove what killed
//! writers left, and stamp the folder with the configuration (`sweep.json`) before anything else.

use std::path::Path;

use crate::store::error::StoreError;
use crate::store::grid::GridListing;
use crate::store::identity::ConfigIdentity;
use crate::store::lock::RunLock;
use crate::store::run_dir::{LOCK, RunDir};

/// What to do with an output folder that holds files already.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Existing {
    /// Refuse it (the default).
    Refuse,
    /// Continue the run in it, if it is of the same configuration (`--resume`).
    Resume,
    /// Remove the run's outputs and the documents made from them
    /// ([`crate::store::run_dir::RunDir::run_outputs`]) and start again (`--force`).
    Overwrite,
}

/// Prepares `dir` for a run of `identity` (sweep `sweep`, of grid `grid`); `_lock` is the proof
/// that this process holds the folder's lock.
pub fn prepare(
    _lock: &RunLock,
    dir: &RunDir,
    identity: &ConfigIdentity,
    grid: &GridListing,
    sweep: &str,
    existing: Existing,
) -> Result<(), StoreError> {
    if holds_files(dir)? {
        match existing {
            Existing::Resume => check_resumable(dir, identity, sweep)?,
            Existing::Overwrite => remove_run_outputs(dir)?,
            Existing::Refuse if dir.sweep_stamp().exists() => {
                return Err(StoreError::RunExists {
                    dir: dir.root().to_path_buf(),
                });
            }
            Existing::Refuse => {
                return Err(StoreError::NotEmpty {
                    dir: dir.root().to_path_buf(),
                });
            }
        }
    }
    let ckpt = dir.checkpoints();
    std::fs::create_dir_all(&ckpt).map_err(StoreError::io("create", &ckpt))?;
    remove_stale_temporaries(dir.root());
    remove_stale_temporaries(&ckpt);
    if !dir.sweep_stamp().exists() {
        identity.write_stamp(dir, grid)?;
    }
    Ok(())
}

/// Whether the folder holds anything but its lock.
fn holds_files(dir: &RunDir) -> Result<bool, StoreError> {
    if !dir.root().exists() {
        return Ok(false);
    }
    let entries = std::fs::read_dir(dir.root()).map_err(StoreError::io("read", dir.root()))?;
    Ok(entries.flatten().any(|e| e.file_name() != LOCK))
}

fn check_resumable(dir: &RunDir, identity: &ConfigIdentity, sweep: &str) -> Result<(), StoreError> {
    let stamp = ConfigIdentity::read_stamp(dir).ok_or_else(|| StoreError::NotARun {
        dir: dir.root().to_path_buf(),
    })?;
    if stamp.hash != identity.hash {
        return Err(StoreError::OtherConfiguration {
            dir: dir.root().to_path_buf(),
            found: stamp.hash,
            expected: identity.hash.clone(),
            sweep: sweep.to_string(),
        });
    }
    Ok(())
}

fn remove_run_outputs(dir: &RunDir) -> Result<(), StoreError> {
    for p in dir.run_outputs() {
        if p.is_dir() {
            std::fs::remove_dir_all(&p).map_err(StoreError::io("remove", &p))?;
        } else if p.exists() {
            std::fs::remove_file(&p).map_err(StoreError::io("remove", &p))?;
        }
    }
    Ok(())
}

/// Removes the temporary files (`.<name>.tmp-<pid>-<n>`, see
/// [`crate::store::tables::write_atomic`]) that a killed run left in `dir`: those whose writing
/// process no longer exists.
fn remove_stale_temporaries(dir: &Path) {
    let Ok(entries) = std::fs::read_dir(dir) else {
        return;
    };
    for entry in entries.flatten() {
        let name = entry.file_name().to_string_lossy().into_owned();
        let Some((_, tail)) = name.strip_prefix('.').and_then(|n| n.rsplit_once(".tmp-")) else {
            continue;
        };
        let Some(pid) = tail.split('-').next().and_then(|p| p.parse::<u32>().ok()) else {
            continue;
        };
        if !Path::new(&format!("/proc/{pid}")).exists() {
            let _ = std::fs::remove_file(entry.path());
        }
    }
}
