//! The checks of `fogcal merge`, before anything is written: each folder of `DIR/shards/` on its
//! own, then the set (one sweep and sharding, no shard missing), then each shard's units against
//! the sweep planned again, then `DIR` itself. Every problem is collected, none stops the checks.

use std::time::SystemTime;

use crate::config::{Config, RawConfig};
use crate::engine::plan;
use crate::store::checkpoint::unit_key;
use crate::store::identity::ConfigIdentity;
use crate::store::merge::problem::{Corruption, Foreignness, MergeError, MergeProblem, ShardSet};
use crate::store::run_dir::{RunDir, SHARD_MANIFEST, SHARDS};
use crate::store::shard::{SHARD_FORMAT, SHARD_TABLES, Shard, ShardManifest, table_file};

/// A shard that passed every check.
#[derive(Debug)]
pub(super) struct Good {
    /// Its folder's name under `shards/`.
    pub folder: String,
    /// Its `shard.json`.
    pub manifest: ShardManifest,
}

/// The shards to merge, in shard order, and the sweep they are of.
#[derive(Debug)]
pub(super) struct Checked {
    pub good: Vec<Good>,
    pub cfg: Config,
}

/// Runs every check on the folders `names` of `dir/shards/`.
pub(super) fn check(dir: &RunDir, names: &[String]) -> Result<Checked, MergeError> {
    let mut problems = Vec::new();
    let mut good = Vec::new();
    for name in names {
        let shard_dir = RunDir::new(dir.shards().join(name));
        match check_folder(&shard_dir, name) {
            Ok(g) => good.push(g),
            Err(p) => problems.push(p),
        }
    }
    let target = choose_target(dir, names, &good, &mut problems);
    good.retain(|g| target.as_ref() == Some(&key(g)));
    good.sort_by_key(|g| g.manifest.shard_index);
    let cfg = check_blocks(&good, &mut problems);
    if let Some((hash, _)) = &target {
        check_unsharded_run(dir, hash, &mut problems);
    }
    match cfg {
        Some(cfg) if problems.is_empty() => Ok(Checked { good, cfg }),
        _ => Err(MergeError::Refused {
            shards_dir: dir.shards(),
            problems,
        }),
    }
}

/// The sweep and sharding of a shard: (configuration hash, number of shards).
type Key = (String, usize);

fn key(g: &Good) -> Key {
    (g.manifest.config_hash.clone(), g.manifest.shard_count)
}

/// A time of a run manifest.
pub(super) fn time(text: &str) -> Option<SystemTime> {
    humantime::parse_rfc3339(text).ok()
}

/// Checks one folder of `DIR/shards/` on its own.
fn check_folder(dir: &RunDir, name: &str) -> Result<Good, MergeProblem> {
    let corrupt = |why| MergeProblem::Corrupt {
        folder: name.to_string(),
        why: Box::new(why),
    };
    let named = Shard::from_folder_name(name);
    let m = read_shard_manifest(dir, name, named)?;
    let claimed = m.shard().folder_name();
    if named.is_none() || claimed != name {
        return Err(MergeProblem::Duplicated {
            folder: name.to_string(),
            claimed,
        });
    }
    if m.format != SHARD_FORMAT {
        return Err(corrupt(Corruption::Format { found: m.format }));
    }
    if blake3::hash(m.config_toml.as_bytes()).to_hex().as_str() != m.config_hash {
        return Err(corrupt(Corruption::ConfigHash {
            recorded: m.config_hash.clone(),
        }));
    }
    check_tables(dir, &m).map_err(corrupt)?;
    let (start, end) = (&m.run.start_time, &m.run.end_time);
    if time(start).is_none() || time(end).is_none() {
        return Err(corrupt(Corruption::Times {
            start: start.clone(),
            end: end.clone(),
        }));
    }
    Ok(Good {
        folder: name.to_string(),
        manifest: m,
    })
}

/// Reads the `shard.json` of folder `name` (whose name is that of shard `named`, if any).
fn read_shard_manifest(
    dir: &RunDir,
    name: &str,
    named: Option<Shard>,
) -> Result<ShardManifest, MergeProblem> {
    match ShardManifest::read(dir) {
        Ok(m) => Ok(m),
        Err(_) if !dir.shard_manifest().exists() => Err(match named {
            Some(shard) => MergeProblem::Incomplete {
                folder: name.to_string(),
                shard,
            },
            None => MergeProblem::NotAShard {
                folder: name.to_string(),
            },
        }),
        Err(e) => Err(MergeProblem::Corrupt {
            folder: name.to_string(),
            why: Box::new(Corruption::Manifest(e)),
        }),
    }
}

/// The partial tables are those of a shard, as recorded when it finished.
fn check_tables(dir: &RunDir, m: &ShardManifest) -> Result<(), Corruption> {
    let expected: Vec<String> = SHARD_TABLES.iter().map(|t| t.to_string()).collect();
    let listed: Vec<String> = m.tables.iter().map(|t| t.name.clone()).collect();
    if listed != expected {
        return Err(Corruption::TableList { listed, expected });
    }
    for recorded in &m.tables {
        match table_file(dir, &recorded.name) {
            Ok(now) if now == *recorded => {}
            Ok(now) => {
                return Err(Corruption::TableChanged {
                    now,
                    recorded: recorded.clone(),
                });
            }
            Err(e) => return Err(Corruption::TableUnreadable(e)),
        }
    }
    Ok(())
}

/// The sweep and sharding of the most complete shards; the others are foreign, and the target's
/// shards without a folder are missing. `None` when no set has more shards than all others.
fn choose_target(
    dir: &RunDir,
    names: &[String],
    good: &[Good],
    problems: &mut Vec<MergeProblem>,
) -> Option<Key> {
    let sets = shard_sets(good);
    let first = sets.first()?;
    if sets.len() > 1 && sets[1].folders.len() == first.folders.len() {
        problems.push(MergeProblem::Mixed {
            sets,
            shards_dir: dir.shards(),
        });
        return None;
    }
    for other in &sets[1..] {
        let why = if other.hash != first.hash {
            Foreignness::Configuration {
                sweep: other.sweep.clone(),
                hash: other.hash.clone(),
                target_shards: first.folders.len(),
                target_sweep: first.sweep.clone(),
                target_hash: first.hash.clone(),
            }
        } else {
            Foreignness::Sharding {
                count: other.count,
                target_count: first.count,
                target_shards: first.folders.len(),
            }
        };
        for folder in &other.folders {
            problems.push(MergeProblem::Foreign {
                folder: folder.clone(),
                why: Box::new(why.clone()),
                shards_dir: dir.shards(),
            });
        }
    }
    let target = (first.hash.clone(), first.count);
    missing_shards(dir, names, good, &target, problems);
    Some(target)
}

/// The complete shards grouped by sweep and sharding, the largest set first (the earliest
/// folder first among equals).
fn shard_sets(good: &[Good]) -> Vec<ShardSet> {
    let mut sets: Vec<ShardSet> = Vec::new();
    for g in good {
        let (hash, count) = key(g);
        match sets
            .iter_mut()
            .find(|s| (&s.hash, s.count) == (&hash, count))
        {
            Some(set) => set.folders.push(g.folder.clone()),
            None => sets.push(ShardSet {
                sweep: g.manifest.sweep.clone(),
                hash,
                count,
                folders: vec![g.folder.clone()],
            }),
        }
    }
    sets.sort_by_key(|s| std::cmp::Reverse(s.folders.len()));
    sets
}

/// Present: a shard of the target that passed, or a folder of its name that did not (named
/// already as incomplete or corrupt). A foreign folder of that name leaves it missing.
fn missing_shards(
    dir: &RunDir,
    names: &[String],
    good: &[Good],
    target: &Key,
    problems: &mut Vec<MergeProblem>,
) {
    let count = target.1;
    for index in 0..count {
        let shard = Shard { index, count };
        let name = shard.folder_name();
        let passed = good.iter().any(|g| g.folder == name && key(g) == *target);
        let failed_check = names.contains(&name) && !good.iter().any(|g| g.folder == name);
        if !passed && !failed_check {
            problems.push(MergeProblem::Missing {
                shard,
                dir: dir.root().to_path_buf(),
            });
        }
    }
}

/// Plans the sweep again from the configuration recorded in the first shard: each shard must
/// hold its block of the planned units exactly. `None` when there is no shard or the
/// configuration does not validate.
fn check_blocks(good: &[Good], problems: &mut Vec<MergeProblem>) -> Option<Config> {
    let first = good.first()?;
    let origin = format!("{SHARDS}/{}/{SHARD_MANIFEST}", first.folder);
    let cfg = match RawConfig::from_toml(&first.manifest.config_toml, &origin)
        .and_then(Config::validate)
    {
        Ok(cfg) => cfg,
        Err(error) => {
            problems.push(MergeProblem::Configuration { origin, error });
            return None;
        }
    };
    let units = plan::units(&cfg);
    for g in good {
        let m = &g.manifest;
        let planned = m.shard().block(units.len());
        let keys: Vec<String> = units[planned.clone()]
            .iter()
            .map(|u| unit_key(&cfg, u))
            .collect();
        if m.sweep_units != units.len()
            || (m.unit_start, m.unit_end) != (planned.start, planned.end)
            || m.units != keys
        {
            problems.push(MergeProblem::Corrupt {
                folder: g.folder.clone(),
                why: Box::new(Corruption::Units {
                    shard: m.shard(),
                    held: m.unit_start..m.unit_end,
                    held_of: m.sweep_units,
                    keys: m.units.len(),
                    planned,
                    planned_of: units.len(),
                }),
            });
        }
    }
    Some(cfg)
}

/// An unsharded run of another configuration in `DIR` itself is not overwritten.
fn check_unsharded_run(dir: &RunDir, hash: &str, problems: &mut Vec<MergeProblem>) {
    if !dir.sweep_stamp().exists() {
        return;
    }
    let stamped = ConfigIdentity::read_stamp(dir).map(|s| s.hash);
    if stamped.as_deref() != Some(hash) {
        problems.push(MergeProblem::OtherRun {
            stamp: dir.sweep_stamp(),
        });
    }
}
