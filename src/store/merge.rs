//! `fogcal merge DIR`: the shards of `DIR/shards/` into the tables of a single-machine run.
//!
//! Everything is checked before anything is written: every folder under `DIR/shards/` (hidden
//! entries aside) must be a complete shard (`shard.json`, see [`super::shard::ShardManifest`]) named
//! `I-of-N`; all of one configuration hash and one N; shards 0..N-1 all present; each holding
//! exactly the units of its block of the planned unit list (planned again from the configuration
//! recorded in `shard.json`); each partial table with the size and blake3 hash recorded when the
//! shard finished. Every problem is named (a missing, incomplete, duplicated, foreign or corrupt
//! shard), and then nothing is written.
//!
//! The tables are then the shards' partial tables concatenated in shard order (the row order of
//! a single-machine run, see [`super`]), written through the same code as `fogcal run`'s
//! ([`crate::app::commands::run::write_tables`]) into a staging folder `DIR/shards/.merge-<pid>/` and renamed
//! into `DIR`; `manifest.json` (an earlier one removed first) is written last, so a present
//! manifest always describes the tables beside it.

use std::path::{Path, PathBuf};
use std::time::SystemTime;

use serde::{Deserialize, Serialize};

use super::shard::{
    SHARD_FORMAT, SHARD_TABLES, Shard, ShardManifest, TableFile, table_file, unit_key,
};
use crate::app::commands::run::{self, FailedUnit, Manifest, RunLock};
use crate::config::{Config, RawConfig};
use crate::error::Error;
use crate::store::tables;

/// The fields `fogcal merge` reads from a shard's own run manifest.
#[derive(Debug, Clone, Deserialize)]
struct ShardRun {
    fogcal_version: String,
    git_commit: String,
    threads: usize,
    units_resumed: usize,
    units_run: usize,
    failed_units: Vec<FailedUnit>,
    tasks_total: u64,
    tasks_run: u64,
    orientations: usize,
    passes: u32,
    steps_per_orientation_run: usize,
    steps_simulated: u64,
    start_time: String,
    end_time: String,
    wall_time_s: f64,
}

/// `manifest.json` of a merged run: the fields of a single run's [`Manifest`] (over all shards:
/// counts summed, `threads` the largest of the shards, `start_time`/`end_time` the earliest start
/// and the latest end, `wall_time_s` the time between them), and `shards`.
#[derive(Debug, Clone, Serialize)]
pub struct MergedManifest {
    #[serde(flatten)]
    pub run: Manifest,
    pub shards: ShardProvenance,
}

/// Where the merged tables come from.
#[derive(Debug, Clone, Serialize)]
pub struct ShardProvenance {
    pub count: usize,
    pub assignment: &'static str,
    pub merged_at: String,
    pub shards: Vec<ShardRecord>,
}

/// One shard, as merged.
#[derive(Debug, Clone, Serialize)]
pub struct ShardRecord {
    pub index: usize,
    pub folder: String,
    pub unit_start: usize,
    pub unit_end: usize,
    pub host: String,
    pub slurm_job_id: Option<String>,
    pub slurm_array_job_id: Option<String>,
    pub slurm_array_task_id: Option<String>,
    pub fogcal_version: String,
    pub git_commit: String,
    pub threads: usize,
    pub start_time: String,
    pub end_time: String,
    pub wall_time_s: f64,
    pub units_failed: usize,
    pub tables: Vec<TableFile>,
}

/// What a merge wrote.
#[derive(Debug)]
pub struct MergeReport {
    pub manifest: MergedManifest,
    /// Notes for the user (shards built by different fogcal versions, ...).
    pub warnings: Vec<String>,
}

/// A shard that passed every check.
struct Good {
    folder: String,
    manifest: ShardManifest,
    run: ShardRun,
}

fn time(text: &str) -> Option<SystemTime> {
    humantime::parse_rfc3339(text).ok()
}

/// Checks one folder of `DIR/shards/`.
fn check_folder(dir: &Path, name: &str) -> Result<Good, String> {
    let named = Shard::from_folder_name(name).filter(|s| s.folder_name() == name);
    let m = match super::shard::read_manifest(dir) {
        Ok(m) => m,
        Err(_) if !dir.join(super::shard::SHARD_MANIFEST).exists() => {
            return Err(match named {
                Some(s) => format!(
                    "shards/{name}: incomplete (no {}): shard {s} has not finished (still running, failed or interrupted); rerun it with `fogcal run SWEEP --shard {s} --out DIR --resume`",
                    super::shard::SHARD_MANIFEST
                ),
                None => format!(
                    "shards/{name}: not a shard folder (expected a folder I-of-N holding {}): move it out of shards/",
                    super::shard::SHARD_MANIFEST
                ),
            });
        }
        Err(e) => {
            return Err(format!(
                "shards/{name}: corrupt: {e}; rerun the shard with --force"
            ));
        }
    };
    let claimed = format!("{}-of-{}", m.shard_index, m.shard_count);
    if named.is_none() || claimed != name {
        return Err(format!(
            "shards/{name}: duplicated: its {} is that of shard {claimed} (a copied or renamed shard folder): remove it",
            super::shard::SHARD_MANIFEST
        ));
    }
    if m.format != SHARD_FORMAT {
        return Err(format!(
            "shards/{name}: corrupt: {} format {} (this fogcal reads {SHARD_FORMAT}): rerun the shard with this fogcal",
            super::shard::SHARD_MANIFEST,
            m.format
        ));
    }
    if blake3::hash(m.config_toml.as_bytes()).to_hex().as_str() != m.config_hash {
        return Err(format!(
            "shards/{name}: corrupt: the configuration in {} does not have its recorded hash {}",
            super::shard::SHARD_MANIFEST,
            m.config_hash
        ));
    }
    let expected: Vec<&str> = SHARD_TABLES.to_vec();
    let listed: Vec<&str> = m.tables.iter().map(|t| t.name.as_str()).collect();
    if listed != expected {
        return Err(format!(
            "shards/{name}: corrupt: {} lists tables {listed:?}, expected {expected:?}",
            super::shard::SHARD_MANIFEST
        ));
    }
    for t in &m.tables {
        match table_file(dir, &t.name) {
            Ok(now) if now == *t => {}
            Ok(now) => {
                return Err(format!(
                    "shards/{name}: corrupt: {} has changed since the shard finished ({} bytes, blake3 {}; recorded {} bytes, blake3 {}): rerun the shard with --force",
                    t.name, now.bytes, now.blake3, t.bytes, t.blake3
                ));
            }
            Err(e) => {
                return Err(format!(
                    "shards/{name}: corrupt: {e}; rerun the shard with --force"
                ));
            }
        }
    }
    let run: ShardRun = serde_json::from_value(m.run.clone()).map_err(|e| {
        format!(
            "shards/{name}: corrupt: the run manifest in {} is not valid: {e}",
            super::shard::SHARD_MANIFEST
        )
    })?;
    if time(&run.start_time).is_none() || time(&run.end_time).is_none() {
        return Err(format!(
            "shards/{name}: corrupt: start_time {:?} / end_time {:?} are not RFC 3339 times",
            run.start_time, run.end_time
        ));
    }
    Ok(Good {
        folder: name.to_string(),
        manifest: m,
        run,
    })
}

fn short(hash: &str) -> &str {
    &hash[..hash.len().min(12)]
}

/// Checks `dir/shards/` and, when every check passes, writes the merged tables into `dir`.
pub fn merge(dir: &Path) -> Result<MergeReport, Error> {
    let shards_dir = dir.join("shards");
    let entries = std::fs::read_dir(&shards_dir).map_err(|e| {
        Error::Other(format!(
            "cannot read {}: {e}; run the shards first (`fogcal run SWEEP --shard I/N --out {}`)",
            shards_dir.display(),
            dir.display()
        ))
    })?;
    let mut names: Vec<String> = entries
        .flatten()
        .filter(|e| e.path().is_dir())
        .map(|e| e.file_name().to_string_lossy().into_owned())
        .filter(|n| !n.starts_with('.'))
        .collect();
    names.sort_by_key(|n| (Shard::from_folder_name(n), n.clone()));
    if names.is_empty() {
        return Err(Error::Other(format!(
            "{} holds no shard folders: run the shards first (`fogcal run SWEEP --shard I/N --out {}`)",
            shards_dir.display(),
            dir.display()
        )));
    }

    let mut problems = Vec::new();
    let mut good = Vec::new();
    for name in &names {
        match check_folder(&shards_dir.join(name), name) {
            Ok(g) => good.push(g),
            Err(p) => problems.push(p),
        }
    }

    // The sweep and sharding of the most shards; the others are foreign.
    let mut groups: Vec<((String, usize), Vec<String>)> = Vec::new();
    for g in &good {
        let key = (g.manifest.config_hash.clone(), g.manifest.shard_count);
        match groups.iter_mut().find(|(k, _)| *k == key) {
            Some((_, members)) => members.push(g.folder.clone()),
            None => groups.push((key, vec![g.folder.clone()])),
        }
    }
    groups.sort_by_key(|(_, members)| std::cmp::Reverse(members.len()));
    let sweep_name = |h: &str| {
        good.iter()
            .find(|g| g.manifest.config_hash == h)
            .map(|g| g.manifest.sweep.clone())
            .unwrap_or_default()
    };
    let mut target = groups.first().map(|(k, _)| k.clone());
    if groups.len() > 1 && groups[0].1.len() == groups[1].1.len() {
        // No majority: which set is the sweep cannot be told; name them all.
        let sets: Vec<String> = groups
            .iter()
            .map(|((h, n), members)| {
                format!(
                    "sweep {:?} (hash {}) in {n} shards: {}",
                    sweep_name(h),
                    short(h),
                    members.join(", ")
                )
            })
            .collect();
        problems.push(format!(
            "mixed: complete shards of {} different sweeps or shardings, none with more shards than the others ({}): keep one set in {}",
            groups.len(),
            sets.join("; "),
            shards_dir.display()
        ));
        target = None;
    }
    if let Some((hash, count)) = &target {
        for ((h, n), members) in &groups[1..] {
            let why = if h != hash {
                format!(
                    "foreign: a run of another configuration (sweep {:?}, hash {}) than the {} shards of sweep {:?} (hash {})",
                    sweep_name(h),
                    short(h),
                    groups[0].1.len(),
                    sweep_name(hash),
                    short(hash)
                )
            } else {
                format!(
                    "foreign: the same sweep split into {n} shards, not {count} like the other {} shards",
                    groups[0].1.len()
                )
            };
            for m in members {
                problems.push(format!(
                    "shards/{m}: {why}; move it out of {}",
                    shards_dir.display()
                ));
            }
        }
        // Present: a shard of the target that passed, or a folder of its name that did not
        // (named above as incomplete or corrupt). A foreign folder of that name leaves it missing.
        for index in 0..*count {
            let name = Shard {
                index,
                count: *count,
            }
            .folder_name();
            let passed = good.iter().any(|g| {
                g.folder == name
                    && (&g.manifest.config_hash, g.manifest.shard_count) == (hash, *count)
            });
            let failed_check = names.contains(&name) && !good.iter().any(|g| g.folder == name);
            if !passed && !failed_check {
                problems.push(format!(
                    "shards/{name}: missing: shard {index}/{count} has not run (`fogcal run SWEEP --shard {index}/{count} --out {}`)",
                    dir.display()
                ));
            }
        }
    }
    good.retain(|g| {
        target.as_ref() == Some(&(g.manifest.config_hash.clone(), g.manifest.shard_count))
    });
    good.sort_by_key(|g| g.manifest.shard_index);

    // Plan the sweep again from its configuration: each shard must hold its block exactly.
    let mut cfg = None;
    if let Some(first) = good.first() {
        let origin = format!("shards/{}/{}", first.folder, super::shard::SHARD_MANIFEST);
        match RawConfig::from_toml(&first.manifest.config_toml, &origin)
            .map_err(Error::from)
            .and_then(|raw| Config::validate(raw).map_err(Error::from))
        {
            Err(e) => problems.push(format!("{origin}: corrupt: its configuration: {e}")),
            Ok(c) => {
                let units = crate::engine::plan::units(&c);
                for g in &good {
                    let m = &g.manifest;
                    let block = Shard {
                        index: m.shard_index,
                        count: m.shard_count,
                    }
                    .block(units.len());
                    let keys: Vec<String> = units[block.clone()]
                        .iter()
                        .map(|u| unit_key(&c, u))
                        .collect();
                    if m.sweep_units != units.len()
                        || (m.unit_start, m.unit_end) != (block.start, block.end)
                        || m.units != keys
                    {
                        problems.push(format!(
                            "shards/{}: corrupt: holds units {}..{} of {} ({} keys), but shard {}/{} of this sweep is units {}..{} of {}",
                            g.folder,
                            m.unit_start,
                            m.unit_end,
                            m.sweep_units,
                            m.units.len(),
                            m.shard_index,
                            m.shard_count,
                            block.start,
                            block.end,
                            units.len()
                        ));
                    }
                }
                cfg = Some(c);
            }
        }
    }

    // An unsharded run of another configuration in DIR itself is not overwritten.
    if let (Some((hash, _)), Ok(bytes)) = (&target, std::fs::read(dir.join("sweep.json"))) {
        let other: Option<String> = serde_json::from_slice::<serde_json::Value>(&bytes)
            .ok()
            .and_then(|v| v["config_hash"].as_str().map(String::from));
        if other.as_deref() != Some(hash.as_str()) {
            problems.push(format!(
                "{}: holds a run of another configuration: merge into its own folder",
                dir.join("sweep.json").display()
            ));
        }
    }

    if !problems.is_empty() {
        return Err(Error::Other(format!(
            "cannot merge {}: {} problem{}, nothing written:\n  {}",
            shards_dir.display(),
            problems.len(),
            if problems.len() == 1 { "" } else { "s" },
            problems.join("\n  ")
        )));
    }
    let cfg = cfg.expect("checked: at least one good shard with a valid configuration");
    let count = good.len();

    // Manifest fields, over the shards.
    let mut warnings = Vec::new();
    let first = &good[0];
    for g in &good[1..] {
        if (&g.run.fogcal_version, &g.run.git_commit)
            != (&first.run.fogcal_version, &first.run.git_commit)
        {
            warnings.push(format!(
                "shards/{} was computed by fogcal {} ({}), shards/{} by {} ({})",
                g.folder,
                g.run.fogcal_version,
                g.run.git_commit,
                first.folder,
                first.run.fogcal_version,
                first.run.git_commit
            ));
        }
    }
    let (start_s, start) = good
        .iter()
        .map(|g| {
            (
                g.run.start_time.clone(),
                time(&g.run.start_time).expect("checked"),
            )
        })
        .min_by_key(|(_, t)| *t)
        .expect("shards");
    let (end_s, end) = good
        .iter()
        .map(|g| {
            (
                g.run.end_time.clone(),
                time(&g.run.end_time).expect("checked"),
            )
        })
        .max_by_key(|(_, t)| *t)
        .expect("shards");
    // In the planned order (a run lists them in the order they finished).
    let mut failed: Vec<FailedUnit> = good
        .iter()
        .flat_map(|g| g.run.failed_units.clone())
        .collect();
    failed.sort_by_key(|f| (f.sigma_index, f.seed));
    let (hash, text) = run::config_identity(&cfg);
    let mut manifest = MergedManifest {
        run: Manifest {
            fogcal_version: env!("CARGO_PKG_VERSION"),
            git_commit: env!("FOGCAL_GIT_COMMIT"),
            sweep: cfg.name.clone(),
            config_hash: hash,
            config: serde_json::to_value(&cfg.raw).expect("serialises"),
            config_toml: text,
            master_seed: cfg.master_seed,
            threads: good.iter().map(|g| g.run.threads).max().unwrap_or(0),
            units_total: first.manifest.sweep_units,
            units_resumed: good.iter().map(|g| g.run.units_resumed).sum(),
            units_run: good.iter().map(|g| g.run.units_run).sum(),
            units_failed: failed.len(),
            failed_units: failed,
            tasks_total: good.iter().map(|g| g.run.tasks_total).sum(),
            tasks_run: good.iter().map(|g| g.run.tasks_run).sum(),
            orientations: first.run.orientations,
            passes: first.run.passes,
            steps_per_orientation_run: first.run.steps_per_orientation_run,
            steps_simulated: good.iter().map(|g| g.run.steps_simulated).sum(),
            start_time: start_s,
            end_time: end_s,
            wall_time_s: end
                .duration_since(start)
                .map(|d| d.as_secs_f64())
                .unwrap_or(0.0),
            tables: vec![
                "runs.parquet".into(),
                "estimates.parquet".into(),
                "summary.parquet".into(),
            ],
            // Filled in once the tables are written: the merge's own memory (the shards' own
            // samples are in their shard.json).
            memory: Vec::new(),
        },
        shards: ShardProvenance {
            count,
            assignment: "contiguous blocks of the planned unit list: shard I of N holds units floor(I*U/N)..floor((I+1)*U/N)",
            merged_at: humantime::format_rfc3339_millis(SystemTime::now()).to_string(),
            shards: good
                .iter()
                .map(|g| ShardRecord {
                    index: g.manifest.shard_index,
                    folder: format!("shards/{}", g.folder),
                    unit_start: g.manifest.unit_start,
                    unit_end: g.manifest.unit_end,
                    host: g.manifest.host.clone(),
                    slurm_job_id: g.manifest.slurm_job_id.clone(),
                    slurm_array_job_id: g.manifest.slurm_array_job_id.clone(),
                    slurm_array_task_id: g.manifest.slurm_array_task_id.clone(),
                    fogcal_version: g.run.fogcal_version.clone(),
                    git_commit: g.run.git_commit.clone(),
                    threads: g.run.threads,
                    start_time: g.run.start_time.clone(),
                    end_time: g.run.end_time.clone(),
                    wall_time_s: g.run.wall_time_s,
                    units_failed: g.run.failed_units.len(),
                    tables: g.manifest.tables.clone(),
                })
                .collect(),
        },
    };

    // Write: staging folder, rename into place, manifest last.
    let _lock = RunLock::acquire(dir)?;
    let io = |what: &str, p: &Path, e: std::io::Error| {
        Error::Other(format!("cannot {what} {}: {e}", p.display()))
    };
    let staging = shards_dir.join(format!(".merge-{}", std::process::id()));
    remove_stale_staging(&shards_dir);
    let scratch = staging.join("scratch");
    std::fs::create_dir_all(&scratch).map_err(|e| io("create", &scratch, e))?;
    let written = (|| -> Result<(), Error> {
        let inputs = |table: &str| -> Vec<PathBuf> {
            good.iter()
                .map(|g| shards_dir.join(&g.folder).join(table))
                .collect()
        };
        run::write_tables(
            &inputs("runs.parquet"),
            &inputs("estimates.parquet"),
            &staging,
            &scratch,
            &cfg,
        )
        .map_err(|e| Error::Other(e.to_string()))?;
        let mut memory = crate::app::memory::MemoryLog::new(100);
        memory.record(100, "tables written");
        manifest.run.memory = memory.samples().to_vec();
        let manifest_path = dir.join("manifest.json");
        if manifest_path.exists() {
            std::fs::remove_file(&manifest_path).map_err(|e| io("remove", &manifest_path, e))?;
        }
        for name in ["runs.parquet", "estimates.parquet", "summary.parquet"] {
            let (from, to) = (staging.join(name), dir.join(name));
            std::fs::rename(&from, &to).map_err(|e| io("move into place", &to, e))?;
        }
        tables::write_bytes_atomic(
            &manifest_path,
            &serde_json::to_vec_pretty(&manifest).expect("serialises"),
        )
        .map_err(|e| Error::Other(e.to_string()))
    })();
    let _ = std::fs::remove_dir_all(&staging);
    written?;
    Ok(MergeReport { manifest, warnings })
}

/// Removes the staging folders of merges whose process no longer runs.
fn remove_stale_staging(shards_dir: &Path) {
    let Ok(entries) = std::fs::read_dir(shards_dir) else {
        return;
    };
    for e in entries.flatten() {
        let name = e.file_name().to_string_lossy().into_owned();
        if let Some(pid) = name
            .strip_prefix(".merge-")
            .and_then(|p| p.parse::<u32>().ok())
            && (pid == std::process::id() || !Path::new(&format!("/proc/{pid}")).exists())
        {
            let _ = std::fs::remove_dir_all(e.path());
        }
    }
}

/// `fogcal merge DIR`: exit 0, or 1 when the merged tables lack failed units (listed), or an
/// error (exit 2) that names every problem.
pub fn command(dir: &Path) -> Result<std::process::ExitCode, Error> {
    let report = merge(dir)?;
    for w in &report.warnings {
        eprintln!("fogcal merge: warning: {w}");
    }
    let m = &report.manifest;
    eprintln!(
        "fogcal merge: sweep {:?}: {} shards, {} units, into {}",
        m.run.sweep,
        m.shards.count,
        m.run.units_total,
        dir.display()
    );
    if !m.run.failed_units.is_empty() {
        eprintln!(
            "fogcal merge: {} units failed; the tables hold the others (see manifest.json):",
            m.run.failed_units.len()
        );
        for f in &m.run.failed_units {
            eprintln!("  {}: {}", f.only, f.error);
        }
        return Ok(std::process::ExitCode::from(1));
    }
    Ok(std::process::ExitCode::SUCCESS)
}
