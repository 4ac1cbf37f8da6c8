//! One file per command: its arguments (clap), what it prints, and its exit status.

pub mod allan;
pub mod compare;
pub mod merge;
pub mod plot;
pub mod predict;
pub mod report;
pub mod run;
pub mod slurm;
pub mod summary;
pub mod verify;

use std::path::PathBuf;

use crate::config::{ConfigError, RawConfig};

/// The sweep file `path`, or the embedded sweep `embedded` (named `embedded_name` in messages).
fn load_raw(
    path: Option<&PathBuf>,
    embedded: &str,
    embedded_name: &str,
) -> Result<RawConfig, ConfigError> {
    match path {
        Some(p) => RawConfig::from_file(p),
        None => RawConfig::from_toml(embedded, embedded_name),
    }
}
