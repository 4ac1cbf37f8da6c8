//! The identity of a run's configuration, and `sweep.json`, the stamp that records it in the
//! output folder before anything else is written, with the grid the run will compute and the
//! cost of each of its points ([`GridListing`]).
//!
//! The identity is the resolved configuration (defaults filled in) serialised as TOML, and its
//! blake3 hash: two runs of the same identity give bit-identical tables. `--resume` continues
//! only a run of the same hash; `compare` compares exactly only runs of the same hash.

use serde::{Deserialize, Serialize};

use crate::config::Config;
use crate::store::error::StoreError;
use crate::store::grid::GridListing;
use crate::store::run_dir::RunDir;
use crate::store::tables::write_bytes_atomic;

/// The canonical text of a resolved configuration and its hash.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct ConfigIdentity {
    /// blake3 of `toml`, hex.
    #[serde(rename = "config_hash")]
    pub hash: String,
    /// The resolved configuration as TOML.
    #[serde(rename = "config_toml")]
    pub toml: String,
}

impl ConfigIdentity {
    /// The identity of `cfg`.
    pub fn of(cfg: &Config) -> Self {
        let toml = toml::to_string(&cfg.raw).expect("a configuration serialises");
        Self {
            hash: blake3::hash(toml.as_bytes()).to_hex().to_string(),
            toml,
        }
    }

    /// Reads the stamp `sweep.json` of `dir`: `None` when it is missing or unreadable (the
    /// folder holds no run of fogcal).
    pub fn read_stamp(dir: &RunDir) -> Option<Self> {
        let bytes = std::fs::read(dir.sweep_stamp()).ok()?;
        serde_json::from_slice(&bytes).ok()
    }

    /// Writes the stamp `sweep.json` into `dir`, atomically: the identity and `grid`, the grid
    /// of the configuration (read back by people and scripts; [`Self::read_stamp`] reads the
    /// identity only).
    pub fn write_stamp(&self, dir: &RunDir, grid: &GridListing) -> Result<(), StoreError> {
        let stamp = Stamp {
            identity: self,
            grid,
        };
        let bytes = serde_json::to_vec_pretty(&stamp).expect("a stamp serialises");
        Ok(write_bytes_atomic(&dir.sweep_stamp(), &bytes)?)
    }
}

/// `sweep.json` as written: `config_hash`, `config_toml`, then `grid`.
#[derive(Serialize)]
struct Stamp<'a> {
    #[serde(flatten)]
    identity: &'a ConfigIdentity,
    grid: &'a GridListing,
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_stamp_keeps_its_field_names_and_reads_back() {
        let cfg = Config::paper();
        let id = ConfigIdentity::of(&cfg);
        assert_eq!(id.hash.len(), 64);
        let tmp = tempfile::tempdir().unwrap();
        let dir = RunDir::new(tmp.path());
        assert_eq!(ConfigIdentity::read_stamp(&dir), None);
        let grid = GridListing::of(&cfg);
        id.write_stamp(&dir, &grid).unwrap();
        let text = std::fs::read_to_string(dir.sweep_stamp()).unwrap();
        // The top-level keys in file order (serde_json's Value would sort them).
        let keys: Vec<&str> = text
            .lines()
            .filter_map(|l| l.strip_prefix("  \""))
            .filter_map(|l| l.split_once('"').map(|(k, _)| k))
            .collect();
        assert_eq!(keys, ["config_hash", "config_toml", "grid"]);
        let v: serde_json::Value = serde_json::from_str(&text).unwrap();
        assert_eq!(
            serde_json::from_value::<GridListing>(v["grid"].clone()).unwrap(),
            grid
        );
        assert_eq!(ConfigIdentity::read_stamp(&dir), Some(id));
    }
}
