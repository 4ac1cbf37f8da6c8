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

/// A whole number >= 0 (`--pass`, `--threads`, `--point`). The flags that take one set
/// `allow_hyphen_values`, so that `--pass -1` reaches this parser and gets its reason, not clap's
/// advice to write `-- -1` (which would make `-1` a positional argument).
pub(crate) fn whole_number<T: std::str::FromStr>(text: &str) -> Result<T, String> {
    text.parse()
        .map_err(|_| format!("`{text}` is not a whole number >= 0 (0, 1, 2, ...)"))
}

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
