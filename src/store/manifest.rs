//! `manifest.json`: what a finished run (or a merge of shards) is, written last, read back as a
//! type by `compare`, `plot`, `report` and `merge`.
//!
//! The JSON fields are those of [`Manifest`], in its order (the file format: names, types and
//! order are kept across versions). A merged run's manifest adds `shards` at the end
//! ([`ShardProvenance`]); a single run's has no such field. `grid` lists the sweep's grid points
//! with their axis values and their cost ([`GridListing`]; absent from manifests written before
//! issue 14). Times are RFC 3339 UTC strings with
//! milliseconds; `wall_time_s` is seconds; memory is MiB.

use std::time::SystemTime;

use serde::{Deserialize, Serialize};

use crate::config::Config;
use crate::store::error::StoreError;
use crate::store::grid::GridListing;
use crate::store::identity::ConfigIdentity;
use crate::store::run_dir::{RunDir, TABLES};
use crate::store::shard::TableFile;
use crate::store::tables::write_bytes_atomic;

/// What the run was doing when memory was sampled.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum MemoryStage {
    /// Simulating its units.
    #[serde(rename = "simulating")]
    Simulating,
    /// After its tables were written.
    #[serde(rename = "tables written")]
    TablesWritten,
}

/// Memory of the process at one moment, MiB (sampled by the application, Linux only).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct MemorySample {
    /// How far the run was, % of its tasks (100 after the tables are written: see `stage`).
    pub percent_done: u32,
    /// What the run was doing.
    pub stage: MemoryStage,
    /// Resident set size now.
    pub rss_mib: f64,
    /// Peak resident set size since the process started.
    pub peak_rss_mib: f64,
}

/// A unit whose computation failed (it has no rows in the tables).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct FailedUnit {
    /// Its grid point.
    pub sigma_index: u32,
    /// The noise level of its grid point, rad/s.
    pub sigma_rad_s: f64,
    /// Its seed.
    pub seed: u32,
    /// Why it failed.
    pub error: String,
    /// The `--only` key that reruns this unit alone.
    pub only: String,
}

/// `manifest.json`. Build it with [`Manifest::new`].
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Manifest {
    /// The version of fogcal that wrote the tables.
    pub fogcal_version: String,
    /// The git commit it was built from (12 hex digits, or `unknown`).
    pub git_commit: String,
    /// The sweep's name.
    pub sweep: String,
    /// blake3 of `config_toml`.
    pub config_hash: String,
    /// The resolved configuration, as JSON.
    pub config: serde_json::Value,
    /// The resolved configuration, as TOML (defaults filled in).
    pub config_toml: String,
    /// The master seed of the sweep.
    pub master_seed: u64,
    /// Worker threads (of a merge: the largest of its shards).
    pub threads: usize,
    /// Vector lanes of the simulation kernels (`--lanes`, `FOGCAL_LANES`, else the CPU's
    /// widest; of a merge: the largest of its shards). The tables do not depend on it. Absent
    /// from manifests written before issue 18: read as 0.
    #[serde(default)]
    pub simd_lanes: usize,
    /// Units of the run.
    pub units_total: usize,
    /// Units taken from checkpoints of an earlier, interrupted run.
    pub units_resumed: usize,
    /// Units computed by this run.
    pub units_run: usize,
    /// Units that failed: `failed_units.len()`.
    pub units_failed: usize,
    /// The failed units.
    pub failed_units: Vec<FailedUnit>,
    /// Orientation runs of all units.
    pub tasks_total: u64,
    /// Orientation runs computed by this run.
    pub tasks_run: u64,
    /// Orientations per pass.
    pub orientations: usize,
    /// Feedback passes.
    pub passes: u32,
    /// IMU steps of one orientation run.
    pub steps_per_orientation_run: usize,
    /// IMU steps simulated by this run.
    pub steps_simulated: u64,
    /// When the run started.
    pub start_time: String,
    /// When it ended.
    pub end_time: String,
    /// Its wall time, s.
    pub wall_time_s: f64,
    /// The tables written: [`TABLES`].
    pub tables: Vec<String>,
    /// Resident memory at every 10 % of the tasks and after the tables (Linux; else empty;
    /// absent from the manifests of fogcal before issue 6, read as empty).
    #[serde(default)]
    pub memory: Vec<MemorySample>,
    /// The sweep's grid: every point, its axis values and its cost in IMU steps (of the whole
    /// sweep, also in a shard's or a merge's manifest). Absent from manifests written before
    /// issue 14: read as `None`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub grid: Option<GridListing>,
    /// Of a merged run only: where its tables come from.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub shards: Option<ShardProvenance>,
}

/// What a run did: the manifest's fields that do not come from the configuration. A merge
/// gives the sums over its shards (see [`crate::store::merge`]).
#[derive(Debug, Clone, PartialEq)]
pub struct Work {
    /// Worker threads.
    pub threads: usize,
    /// Vector lanes of the kernels.
    pub simd_lanes: usize,
    /// Units of the run.
    pub units_total: usize,
    /// Units resumed from checkpoints.
    pub units_resumed: usize,
    /// Units computed.
    pub units_run: usize,
    /// The failed units.
    pub failed_units: Vec<FailedUnit>,
    /// Orientation runs of all units.
    pub tasks_total: u64,
    /// Orientation runs computed.
    pub tasks_run: u64,
    /// Orientations per pass.
    pub orientations: usize,
    /// Feedback passes.
    pub passes: u32,
    /// IMU steps of one orientation run.
    pub steps_per_orientation_run: usize,
    /// IMU steps simulated.
    pub steps_simulated: u64,
    /// Start, RFC 3339 ([`rfc3339`]).
    pub start_time: String,
    /// End, RFC 3339.
    pub end_time: String,
    /// Wall time, s.
    pub wall_time_s: f64,
    /// Memory samples.
    pub memory: Vec<MemorySample>,
}

/// A time as the manifest writes it: RFC 3339, UTC, milliseconds.
pub fn rfc3339(t: SystemTime) -> String {
    humantime::format_rfc3339_millis(t).to_string()
}

impl Manifest {
    /// The manifest of the run of `cfg` that did `work`, written by this fogcal.
    pub fn new(cfg: &Config, work: Work) -> Self {
        let identity = ConfigIdentity::of(cfg);
        Self {
            fogcal_version: env!("CARGO_PKG_VERSION").to_string(),
            git_commit: env!("FOGCAL_GIT_COMMIT").to_string(),
            sweep: cfg.name.clone(),
            config_hash: identity.hash,
            config: serde_json::to_value(&cfg.raw).expect("a configuration serialises"),
            config_toml: identity.toml,
            master_seed: cfg.master_seed,
            threads: work.threads,
            simd_lanes: work.simd_lanes,
            units_total: work.units_total,
            units_resumed: work.units_resumed,
            units_run: work.units_run,
            units_failed: work.failed_units.len(),
            failed_units: work.failed_units,
            tasks_total: work.tasks_total,
            tasks_run: work.tasks_run,
            orientations: work.orientations,
            passes: work.passes,
            steps_per_orientation_run: work.steps_per_orientation_run,
            steps_simulated: work.steps_simulated,
            start_time: work.start_time,
            end_time: work.end_time,
            wall_time_s: work.wall_time_s,
            tables: TABLES.iter().map(|t| t.to_string()).collect(),
            memory: work.memory,
            grid: Some(GridListing::of(cfg)),
            shards: None,
        }
    }

    /// Reads `manifest.json` of the run folder `dir`.
    pub fn read(dir: &RunDir) -> Result<Self, StoreError> {
        let path = dir.manifest();
        let bytes = std::fs::read(&path).map_err(|source| StoreError::ManifestUnreadable {
            path: path.clone(),
            source,
        })?;
        serde_json::from_slice(&bytes)
            .map_err(|source| StoreError::ManifestInvalid { path, source })
    }

    /// Writes `manifest.json` into `dir`, atomically.
    pub fn write(&self, dir: &RunDir) -> Result<(), StoreError> {
        let bytes = serde_json::to_vec_pretty(self).expect("a manifest serialises");
        Ok(write_bytes_atomic(&dir.manifest(), &bytes)?)
    }

    /// The solver the run was configured with (`identification.solver`), if recorded.
    pub fn configured_solver(&self) -> Option<&str> {
        self.config.pointer("/identification/solver")?.as_str()
    }
}

/// Where the tables of a merged run come from.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ShardProvenance {
    /// Shards merged.
    pub count: usize,
    /// How units were assigned to shards ([`ASSIGNMENT`]).
    pub assignment: String,
    /// When the merge ran.
    pub merged_at: String,
    /// The shards, in shard order.
    pub shards: Vec<ShardRecord>,
}

/// How `fogcal run --shard` assigns units to shards, as the merged manifest records it.
pub const ASSIGNMENT: &str = "contiguous blocks of the planned unit list: shard I of N holds units floor(I*U/N)..floor((I+1)*U/N)";

/// One shard, as merged.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ShardRecord {
    /// Its index.
    pub index: usize,
    /// Its folder, relative to the merged run's (`shards/I-of-N`).
    pub folder: String,
    /// Its first unit in the planned unit list.
    pub unit_start: usize,
    /// One past its last unit.
    pub unit_end: usize,
    /// The host it ran on.
    pub host: String,
    /// `SLURM_JOB_ID` of its task.
    pub slurm_job_id: Option<String>,
    /// `SLURM_ARRAY_JOB_ID` of its task.
    pub slurm_array_job_id: Option<String>,
    /// `SLURM_ARRAY_TASK_ID` of its task.
    pub slurm_array_task_id: Option<String>,
    /// The fogcal version that ran it.
    pub fogcal_version: String,
    /// Its git commit.
    pub git_commit: String,
    /// Its threads.
    pub threads: usize,
    /// Its vector lanes.
    #[serde(default)]
    pub simd_lanes: usize,
    /// Its start.
    pub start_time: String,
    /// Its end.
    pub end_time: String,
    /// Its wall time, s.
    pub wall_time_s: f64,
    /// Its failed units.
    pub units_failed: usize,
    /// Its partial tables, with sizes and hashes.
    pub tables: Vec<TableFile>,
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::config::Config;

    fn work() -> Work {
        Work {
            threads: 2,
            simd_lanes: 4,
            units_total: 12,
            units_resumed: 3,
            units_run: 9,
            failed_units: vec![FailedUnit {
                sigma_index: 1,
                sigma_rad_s: 1e-7,
                seed: 4,
                error: "non-finite result".into(),
                only: "sigma=1e-7,seed=4".into(),
            }],
            tasks_total: 288,
            tasks_run: 216,
            orientations: 12,
            passes: 2,
            steps_per_orientation_run: 1200,
            steps_simulated: 259_200,
            start_time: rfc3339(SystemTime::UNIX_EPOCH),
            end_time: rfc3339(SystemTime::UNIX_EPOCH + std::time::Duration::from_millis(1500)),
            wall_time_s: 1.4999999999999998,
            memory: vec![
                MemorySample {
                    percent_done: 10,
                    stage: MemoryStage::Simulating,
                    rss_mib: 101.3,
                    peak_rss_mib: 0.1 + 0.2,
                },
                MemorySample {
                    percent_done: 100,
                    stage: MemoryStage::TablesWritten,
                    rss_mib: 1e-300,
                    peak_rss_mib: 123.456_789_012_345_67,
                },
            ],
        }
    }

    fn cfg() -> Config {
        Config::from_toml(include_str!("../../sweeps/smoke.toml"), "sweeps/smoke.toml").unwrap()
    }

    #[test]
    fn written_then_read_back_equal() {
        let tmp = tempfile::tempdir().unwrap();
        let dir = RunDir::new(tmp.path());
        let m = Manifest::new(&cfg(), work());
        m.write(&dir).unwrap();
        assert_eq!(Manifest::read(&dir).unwrap(), m);
        // And a merged one, with its shards.
        let mut merged = m.clone();
        merged.shards = Some(ShardProvenance {
            count: 1,
            assignment: ASSIGNMENT.into(),
            merged_at: rfc3339(SystemTime::UNIX_EPOCH),
            shards: vec![ShardRecord {
                index: 0,
                folder: "shards/0-of-1".into(),
                unit_start: 0,
                unit_end: 12,
                host: "node-1".into(),
                slurm_job_id: Some("17".into()),
                slurm_array_job_id: None,
                slurm_array_task_id: Some("0".into()),
                fogcal_version: "0.1.0".into(),
                git_commit: "abc".into(),
                threads: 2,
                simd_lanes: 4,
                start_time: m.start_time.clone(),
                end_time: m.end_time.clone(),
                wall_time_s: 1.5,
                units_failed: 1,
                tables: vec![TableFile {
                    name: "runs.parquet".into(),
                    bytes: 1234,
                    blake3: "00ff".into(),
                }],
            }],
        });
        merged.write(&dir).unwrap();
        assert_eq!(Manifest::read(&dir).unwrap(), merged);
    }

    #[test]
    fn the_json_fields_are_the_file_format() {
        let m = Manifest::new(&cfg(), work());
        let text = serde_json::to_string_pretty(&m).unwrap();
        // The top-level keys in file order (serde_json's Value would sort them).
        let keys: Vec<&str> = text
            .lines()
            .filter_map(|l| l.strip_prefix("  \""))
            .filter_map(|l| l.split_once('"').map(|(k, _)| k))
            .collect();
        let v: serde_json::Value = serde_json::from_str(&text).unwrap();
        assert_eq!(
            keys,
            [
                "fogcal_version",
                "git_commit",
                "sweep",
                "config_hash",
                "config",
                "config_toml",
                "master_seed",
                "threads",
                "simd_lanes",
                "units_total",
                "units_resumed",
                "units_run",
                "units_failed",
                "failed_units",
                "tasks_total",
                "tasks_run",
                "orientations",
                "passes",
                "steps_per_orientation_run",
                "steps_simulated",
                "start_time",
                "end_time",
                "wall_time_s",
                "tables",
                "memory",
                "grid",
            ]
        );
        assert_eq!(v["grid"]["units"], 12);
        assert_eq!(v["grid"]["points"][2]["sigma_rad_s"], 1e-6);
        assert_eq!(v["units_failed"], 1);
        assert_eq!(v["memory"][1]["stage"], "tables written");
        assert_eq!(v["memory"][0]["stage"], "simulating");
        assert_eq!(
            v["tables"],
            serde_json::json!(["runs.parquet", "estimates.parquet", "summary.parquet"])
        );
        assert_eq!(v["config"]["name"], "smoke");
        assert_eq!(
            v["config_hash"].as_str().unwrap(),
            blake3::hash(v["config_toml"].as_str().unwrap().as_bytes())
                .to_hex()
                .as_str()
        );
        assert_eq!(v["start_time"], "1970-01-01T00:00:00.000Z");
    }

    #[test]
    fn the_committed_baseline_manifest_reads() {
        let dir = RunDir::new(concat!(env!("CARGO_MANIFEST_DIR"), "/results/baseline"));
        let m = Manifest::read(&dir).unwrap();
        assert_eq!(m.sweep, "nightly");
        assert_eq!(m.units_failed, m.failed_units.len());
        assert_eq!(m.configured_solver(), Some("closed-form"));
        assert!(m.shards.is_none());
        // Baselines made before the memory samples have none; a regenerated one (issue 13) has
        // them, in the order of the run.
        assert!(
            m.memory.windows(2).all(
                |w| w[0].percent_done <= w[1].percent_done && w[0].rss_mib <= w[1].peak_rss_mib
            )
        );
    }

    #[test]
    fn read_errors_name_the_file_and_say_what_to_do() {
        let tmp = tempfile::tempdir().unwrap();
        let dir = RunDir::new(tmp.path().join("unfinished"));
        let err = Manifest::read(&dir).unwrap_err().to_string();
        assert!(err.contains("unfinished/manifest.json"), "{err}");
        assert!(err.contains("finished run"), "{err}");
        std::fs::create_dir_all(dir.root()).unwrap();
        std::fs::write(dir.manifest(), "{\"sweep\": ").unwrap();
        let err = Manifest::read(&dir).unwrap_err().to_string();
        assert!(
            err.contains("unfinished/manifest.json is not valid"),
            "{err}"
        );
        assert!(err.contains("regenerate the run"), "{err}");
        // Valid JSON, but not a manifest: the missing field is named.
        std::fs::write(dir.manifest(), "{\"sweep\": \"x\"}").unwrap();
        let err = Manifest::read(&dir).unwrap_err().to_string();
        assert!(err.contains("missing field"), "{err}");
    }
}
