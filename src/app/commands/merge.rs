//! `fogcal merge DIR`: the shards of `DIR/shards/` into the tables of one run (the checks and
//! the files: [`crate::store::merge`]). Exit 0, or 1 when the merged tables lack failed units
//! (listed), or an error (exit 2) that names every problem.

use crate::app::output::errln;
use std::path::PathBuf;
use std::process::ExitCode;

use crate::analysis::predict::summary_predictions;
use crate::app::env;
use crate::app::error::Error;
use crate::app::memory;
use crate::store::lock::LockOwner;
use crate::store::manifest::MemoryStage;
use crate::store::merge::merge;
use crate::store::run_dir::RunDir;

/// The arguments of `fogcal merge`.
#[derive(Debug, clap::Args)]
pub struct MergeArgs {
    /// The output folder the shards ran into (`--out` of `fogcal run --shard`).
    pub dir: PathBuf,
}

/// Runs the command.
pub fn run(args: MergeArgs) -> Result<ExitCode, Error> {
    let dir = RunDir::new(&args.dir);
    let me = LockOwner::this_process(env::hostname());
    let report = merge(&dir, &me, summary_predictions, || {
        memory::sample(100, MemoryStage::TablesWritten)
            .into_iter()
            .collect()
    })?;
    if let Some(stale) = &report.taken_over {
        errln!("fogcal: {stale}");
    }
    for w in &report.warnings {
        errln!("fogcal merge: warning: {w}");
    }
    let m = &report.manifest;
    errln!(
        "fogcal merge: sweep {:?}: {} shards, {} units, into {}",
        m.sweep,
        m.shards.as_ref().map_or(0, |s| s.count),
        m.units_total,
        args.dir.display()
    );
    if m.failed_units.is_empty() {
        return Ok(ExitCode::SUCCESS);
    }
    errln!(
        "fogcal merge: {} units failed; the tables hold the others (see manifest.json):",
        m.failed_units.len()
    );
    for f in &m.failed_units {
        errln!("  {}: {}", f.only, f.error);
    }
    Ok(ExitCode::from(1))
}
