//! What a folder holds as far as `fogcal run` goes, and the command that finishes or rebuilds
//! it: the advice of the messages about a missing or damaged table, so that they name the step
//! that (re)writes the file instead of a vague "rerun the step that produced it".
//!
//! The state follows from the files `fogcal run` writes in order ([`crate::store::run_dir`]):
//! `sweep.json` first, `manifest.json` last; a merged run's manifest has `shards`. The sweep
//! file's path is recorded nowhere, so the commands say `SWEEP` and name the sweep (its resolved
//! configuration is in `sweep.json`).

use std::path::Path;

use crate::store::identity::ConfigIdentity;
use crate::store::manifest::Manifest;
use crate::store::run_dir::{MANIFEST, RunDir, SWEEP_STAMP, TABLES};
use crate::store::shell::quote_os;

/// What a folder holds.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum RunState {
    /// No `sweep.json`: no run of fogcal (or not a folder at all).
    NotARun,
    /// `sweep.json` of sweep `sweep` but no `manifest.json`: interrupted, failed or running.
    Unfinished {
        /// The sweep's name.
        sweep: String,
    },
    /// A finished single run of sweep `sweep` (tables rebuilt from its checkpoints).
    Finished {
        /// The sweep's name.
        sweep: String,
    },
    /// A finished merge of shards (tables rebuilt from the shards).
    Merged,
}

impl RunState {
    /// The state of the folder `dir`.
    pub fn of(dir: &RunDir) -> Self {
        if let Ok(m) = Manifest::read(dir) {
            return match m.shards {
                Some(_) => Self::Merged,
                None => Self::Finished { sweep: m.sweep },
            };
        }
        match ConfigIdentity::read_stamp(dir) {
            Some(id) => Self::Unfinished {
                sweep: sweep_name(&id.toml),
            },
            None => Self::NotARun,
        }
    }
}

/// The `name` of a resolved configuration's TOML (`?` when it has none).
fn sweep_name(toml: &str) -> String {
    toml.parse::<toml::Table>()
        .ok()
        .and_then(|t| t.get("name")?.as_str().map(str::to_string))
        .unwrap_or_else(|| "?".to_string())
}

/// `fogcal run SWEEP --out DIR --resume`, DIR quoted, with what SWEEP is.
fn resume_command(dir: &RunDir, sweep: &str) -> String {
    format!(
        "`fogcal run SWEEP --out {} --resume` (SWEEP: the sweep file of {sweep:?}; its resolved configuration is in {})",
        quote_os(dir.root().as_os_str()),
        dir.sweep_stamp().display()
    )
}

/// What to do about the folder `dir`, whose finished run's file is missing or damaged: the
/// command that finishes the run or rebuilds its tables.
pub fn rebuild_advice(dir: &RunDir) -> String {
    match RunState::of(dir) {
        RunState::NotARun => format!(
            "{} holds no {SWEEP_STAMP}, so it is not the output folder of a fogcal run: give the output folder of a finished run (`fogcal run ... --out DIR`)",
            dir.root().display()
        ),
        RunState::Unfinished { sweep } => format!(
            "the run in {} has not finished (no {MANIFEST}: it was interrupted or is still running): finish it with {}",
            dir.root().display(),
            resume_command(dir, &sweep)
        ),
        RunState::Finished { sweep } => format!(
            "{} rebuilds the tables of this finished run from its checkpoints",
            resume_command(dir, &sweep)
        ),
        RunState::Merged => format!(
            "`fogcal merge {}` rebuilds the tables of this merged run from its shards",
            quote_os(dir.root().as_os_str())
        ),
    }
}

/// What to do about the file `path`, missing or damaged: for a table of a run folder
/// ([`TABLES`]) or a checkpoint, the command that rebuilds it; `None` for another file.
pub fn file_advice(path: &Path) -> Option<String> {
    let name = path.file_name()?.to_str()?;
    let parent = path.parent()?;
    if TABLES.contains(&name) {
        return Some(rebuild_advice(&RunDir::new(parent)));
    }
    let run = parent.parent()?;
    if RunDir::new(run).checkpoints() == parent && name.ends_with(".parquet") {
        let sweep = ConfigIdentity::read_stamp(&RunDir::new(run))
            .map_or_else(|| "?".to_string(), |id| sweep_name(&id.toml));
        return Some(format!(
            "{} recomputes a deleted checkpoint",
            resume_command(&RunDir::new(run), &sweep)
        ));
    }
    None
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::config::Config;

    #[test]
    fn the_state_follows_the_stamp_and_the_manifest() {
        let tmp = tempfile::tempdir().unwrap();
        let dir = RunDir::new(tmp.path().join("my run"));
        assert_eq!(RunState::of(&dir), RunState::NotARun);
        std::fs::create_dir_all(dir.root()).unwrap();
        let cfg = Config::paper();
        ConfigIdentity::of(&cfg)
            .write_stamp(&dir, &crate::store::grid::GridListing::of(&cfg))
            .unwrap();
        let sweep = cfg.name.clone();
        assert_eq!(
            RunState::of(&dir),
            RunState::Unfinished {
                sweep: sweep.clone()
            }
        );
        let advice = rebuild_advice(&dir);
        assert!(advice.contains("has not finished"), "{advice}");
        assert!(advice.contains("--out '"), "the folder is quoted: {advice}");
        assert!(advice.contains("--resume"), "{advice}");
        let table = file_advice(&dir.estimates()).unwrap();
        assert_eq!(table, advice);
        assert!(
            file_advice(&dir.checkpoint(0, 1).runs)
                .unwrap()
                .contains("recomputes")
        );
        assert_eq!(file_advice(&dir.root().join("other.parquet")), None);
    }
}
