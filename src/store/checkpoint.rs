//! Checkpoints: the partial tables of each finished unit in `checkpoints/`, written as the units
//! finish, so that an interrupted run resumes where it stopped.
//!
//! A unit's checkpoint is a `runs` and an `estimates` file ([`RunDir::checkpoint`]), each written
//! atomically, the estimates last: a unit is done when both exist. On resume the files are read
//! back; a file that does not read back is removed and its unit recomputed.

use crate::config::Config;
use crate::model::experiment::{Experiment, PassOutcome, UnitNoise};
use crate::store::error::StoreError;
use crate::store::manifest::FailedUnit;
use crate::store::records;
use crate::store::run_dir::RunDir;
use crate::store::tables::{self, TableError};

/// The key that names a unit in messages, in `failed_units` and in `shard.json`, as `--only`
/// takes it: `sigma=S,seed=N`, or `point=I,seed=N` in a sweep with axes (where a sigma names
/// several grid points).
pub fn unit_key(cfg: &Config, u: &UnitNoise) -> String {
    if cfg.axes.is_empty() {
        format!("sigma={:e},seed={}", u.sigma_rad_s, u.seed)
    } else {
        format!("point={},seed={}", u.sigma_index, u.seed)
    }
}

impl FailedUnit {
    /// Unit `u` of `cfg`, failed with `error`.
    pub fn new(cfg: &Config, u: &UnitNoise, error: String) -> Self {
        Self {
            sigma_index: u.sigma_index,
            sigma_rad_s: u.sigma_rad_s,
            seed: u.seed,
            error,
            only: unit_key(cfg, u),
        }
    }

    /// Whether this is unit `u`.
    pub fn is(&self, u: &UnitNoise) -> bool {
        (self.sigma_index, self.seed) == (u.sigma_index, u.seed)
    }
}

/// A checkpoint that did not read back: removed, its unit to be recomputed.
#[derive(Debug)]
pub struct Discarded {
    /// The unit.
    pub unit: UnitNoise,
    /// What was wrong with its files.
    pub reason: TableError,
}

/// The checkpoints found for the units of a run.
#[derive(Debug, Default)]
pub struct Scan {
    /// Units with a complete checkpoint, in the order given.
    pub done: Vec<UnitNoise>,
    /// Units without one (including the discarded), in the order given.
    pub pending: Vec<UnitNoise>,
    /// Checkpoints that did not read back.
    pub discarded: Vec<Discarded>,
}

/// Looks for the checkpoints of `units` in `dir`, reading every one back.
pub fn scan(dir: &RunDir, units: &[UnitNoise]) -> Scan {
    let mut scan = Scan::default();
    for u in units {
        let files = dir.checkpoint(u.sigma_index, u.seed);
        if files.exist() {
            let read = tables::read_runs(&files.runs)
                .and_then(|_| tables::read_estimates(&files.estimates));
            match read {
                Ok(_) => {
                    scan.done.push(*u);
                    continue;
                }
                Err(reason) => {
                    let _ = std::fs::remove_file(&files.runs);
                    let _ = std::fs::remove_file(&files.estimates);
                    scan.discarded.push(Discarded { unit: *u, reason });
                }
            }
        }
        scan.pending.push(*u);
    }
    scan
}

/// Whether unit `u` has its checkpoint in `dir`.
pub fn exists(dir: &RunDir, u: &UnitNoise) -> bool {
    dir.checkpoint(u.sigma_index, u.seed).exist()
}

/// Writes the checkpoint of unit `u`, finished with `passes` on experiment `exp`. A unit whose
/// results are not finite fails instead, without a checkpoint: it is returned as failed.
pub fn write(
    dir: &RunDir,
    exp: &Experiment,
    cfg: &Config,
    u: &UnitNoise,
    passes: &[PassOutcome],
) -> Result<Option<FailedUnit>, StoreError> {
    let files = dir.checkpoint(u.sigma_index, u.seed);
    let (run_rows, est_rows) = records::rows(exp, cfg, u, passes);
    // Estimates last: a unit is done only when both files exist.
    let written = tables::write_runs(&files.runs, &run_rows)
        .and_then(|()| tables::write_estimates(&files.estimates, &est_rows));
    match written {
        Ok(()) => Ok(None),
        // A non-finite result fails its unit, never the table.
        Err(e @ TableError::NonFinite { .. }) => {
            let _ = std::fs::remove_file(&files.runs);
            Ok(Some(FailedUnit::new(
                cfg,
                u,
                format!("non-finite result: {e}"),
            )))
        }
        Err(e) => Err(StoreError::Checkpoint(e)),
    }
}

/// The number of units with a checkpoint in `dir` (for messages after a storage failure).
pub fn count(dir: &RunDir) -> usize {
    std::fs::read_dir(dir.checkpoints()).map_or(0, |entries| {
        entries
            .filter_map(Result::ok)
            .filter(|e| RunDir::is_unit_checkpoint(&e.file_name().to_string_lossy()))
            .count()
    })
}
