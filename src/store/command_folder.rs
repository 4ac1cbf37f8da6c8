//! The output folder of a command that writes a few files of its own (`fogcal allan`,
//! `fogcal predict`): it may be missing or empty; one that holds only the command's earlier
//! outputs (and the temporary files of an interrupted atomic write) is refused unless `--force`;
//! one that holds anything else is refused, `--force` or not, so that no user file is ever
//! overwritten.

use std::path::{Path, PathBuf};

/// Why a command's output folder cannot be used.
#[derive(Debug, thiserror::Error)]
pub enum FolderRefusal {
    /// The path exists and is not a folder.
    #[error("--out {}: not a folder", path.display())]
    NotAFolder {
        /// The path given.
        path: PathBuf,
    },
    /// The folder holds files the command did not write.
    #[error(
        "output folder {} is not empty and is not the output of fogcal {command} (it holds {}{}): choose a new or empty folder with --out",
        path.display(),
        shown.join(", "),
        if *more { ", ..." } else { "" }
    )]
    Foreign {
        /// The folder.
        path: PathBuf,
        /// The command.
        command: &'static str,
        /// The first few foreign names.
        shown: Vec<String>,
        /// Whether there are more than those shown.
        more: bool,
    },
    /// The folder holds an earlier output of the command, and `--force` was not given.
    #[error(
        "output folder {} holds an earlier output of fogcal {command}: use --force to overwrite it, or --out to choose another folder",
        path.display()
    )]
    Earlier {
        /// The folder.
        path: PathBuf,
        /// The command.
        command: &'static str,
    },
    /// The folder cannot be listed.
    #[error("cannot read {}: {source}", path.display())]
    Unreadable {
        /// The folder.
        path: PathBuf,
        /// What the file system said.
        #[source]
        source: std::io::Error,
    },
}

/// Checks that `command` may write its `outputs` into `out` (see the module doc).
pub fn check(
    out: &Path,
    command: &'static str,
    outputs: &[&str],
    force: bool,
) -> Result<(), FolderRefusal> {
    if !out.exists() {
        return Ok(());
    }
    if !out.is_dir() {
        return Err(FolderRefusal::NotAFolder {
            path: out.to_path_buf(),
        });
    }
    let names: Vec<String> = std::fs::read_dir(out)
        .map_err(|source| FolderRefusal::Unreadable {
            path: out.to_path_buf(),
            source,
        })?
        .flatten()
        .map(|e| e.file_name().to_string_lossy().into_owned())
        .collect();
    let ours = |n: &str| {
        outputs.contains(&n) || outputs.iter().any(|o| n.starts_with(&format!(".{o}.tmp-")))
    };
    let foreign: Vec<&String> = names.iter().filter(|n| !ours(n)).collect();
    if !foreign.is_empty() {
        return Err(FolderRefusal::Foreign {
            path: out.to_path_buf(),
            command,
            shown: foreign.iter().take(5).map(|s| s.to_string()).collect(),
            more: foreign.len() > 5,
        });
    }
    if !names.is_empty() && !force {
        return Err(FolderRefusal::Earlier {
            path: out.to_path_buf(),
            command,
        });
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn missing_empty_own_and_foreign_folders() {
        let dir = tempfile::tempdir().unwrap();
        let out = dir.path().join("out");
        assert!(check(&out, "allan", &["a.parquet"], false).is_ok());
        std::fs::create_dir(&out).unwrap();
        assert!(check(&out, "allan", &["a.parquet"], false).is_ok());
        std::fs::write(out.join("a.parquet"), b"x").unwrap();
        std::fs::write(out.join(".a.parquet.tmp-1"), b"x").unwrap();
        let e = check(&out, "allan", &["a.parquet"], false).unwrap_err();
        assert!(matches!(e, FolderRefusal::Earlier { .. }), "{e}");
        assert!(check(&out, "allan", &["a.parquet"], true).is_ok());
        std::fs::write(out.join("notes.txt"), b"x").unwrap();
        let e = check(&out, "allan", &["a.parquet"], true).unwrap_err();
        assert!(e.to_string().contains("notes.txt"), "{e}");
        let file = out.join("notes.txt");
        assert!(matches!(
            check(&file, "allan", &[], true),
            Err(FolderRefusal::NotAFolder { .. })
        ));
    }
}
