//! The sbatch scripts that run a sweep as a Slurm job array and merge it, and their submission
//! (the command: `crate::app::commands::slurm`).
//!
//! Two scripts go to `OUT/slurm/` (logs to `OUT/slurm/logs/`):
//! - `array.sbatch`: `#SBATCH --array=0-(N-1)`; task K runs
//!   `fogcal run SWEEP --shard slurm/N --out OUT --resume --yes --quiet --threads $SLURM_CPUS_PER_TASK`
//!   with the absolute paths of this fogcal binary and of the sweep file. `slurm/N` takes the
//!   task id as the shard index, so failed tasks can be rerun alone with
//!   `sbatch --array=K[,L...] OUT/slurm/array.sbatch`; a shard that is complete is skipped.
//! - `merge.sbatch`: `fogcal merge OUT`, submitted with `--dependency=afterok:<array job id>`
//!   (and `--kill-on-invalid-dep=yes`, so that it is cancelled rather than left pending when a task
//!   fails).
//!
//! With `--submit`, both are submitted with `sbatch --parsable`.

use std::path::{Path, PathBuf};
use std::process::Command;

use crate::store::run_dir::RunDir;
use crate::store::tables::{self, TableError};

/// What `fogcal slurm` cannot do.
#[derive(Debug, thiserror::Error)]
pub enum SlurmError {
    /// A value that cannot go onto an `#SBATCH` line.
    #[error(
        "fogcal slurm: {what} {value:?} cannot go onto an #SBATCH line (it is empty or holds whitespace or quotes): choose another"
    )]
    Directive {
        /// The option.
        what: &'static str,
        /// Its value.
        value: String,
    },
    /// `--array 0`, or more tasks than units.
    #[error(
        "fogcal slurm: --array {array}: sweep {sweep:?} has {units} units, so use 1 to {units} array tasks"
    )]
    Array {
        /// `--array`.
        array: usize,
        /// The sweep's name.
        sweep: String,
        /// Its units.
        units: usize,
    },
    /// `--array 0` (of a job built directly).
    #[error("fogcal slurm: --array must be at least 1")]
    NoTasks,
    /// `--cpus-per-task 0`.
    #[error("fogcal slurm: --cpus-per-task must be at least 1")]
    NoCpus,
    /// A path that cannot be made absolute.
    #[error("fogcal slurm: {what} {}: {source}", path.display())]
    Path {
        /// What the path is.
        what: &'static str,
        /// The path.
        path: PathBuf,
        /// The cause.
        #[source]
        source: std::io::Error,
    },
    /// This binary cannot be found.
    #[error("fogcal slurm: cannot find this fogcal binary: {0}")]
    Exe(#[source] std::io::Error),
    /// The log folder cannot be created.
    #[error("cannot create {}: {source}", path.display())]
    Logs {
        /// The folder.
        path: PathBuf,
        /// The cause.
        #[source]
        source: std::io::Error,
    },
    /// A script cannot be written.
    #[error(transparent)]
    Script(#[from] TableError),
    /// sbatch cannot be run.
    #[error(
        "cannot run sbatch: {0}; is Slurm's client installed and on PATH (and SLURM_CONF set)?"
    )]
    NoSbatch(#[source] std::io::Error),
    /// sbatch refused.
    #[error("sbatch {args} {} failed ({status}): {stderr}", script.display())]
    Sbatch {
        /// Its arguments.
        args: String,
        /// The script.
        script: PathBuf,
        /// Its exit status.
        status: std::process::ExitStatus,
        /// What it printed.
        stderr: String,
    },
    /// sbatch printed no job id.
    #[error("sbatch --parsable {} printed {stdout:?}, not a job id", script.display())]
    NoJobId {
        /// The script.
        script: PathBuf,
        /// What it printed.
        stdout: String,
    },
}

/// A job array of one sweep.
#[derive(Debug, Clone)]
pub struct SlurmJob {
    /// The sweep's `name` (job names).
    pub name: String,
    /// This fogcal binary, absolute.
    pub exe: PathBuf,
    /// The sweep file, absolute.
    pub sweep: PathBuf,
    /// The output folder, absolute.
    pub out: PathBuf,
    /// Number of array tasks = shards.
    pub array: usize,
    /// `#SBATCH --partition`.
    pub partition: Option<String>,
    /// `#SBATCH --time`.
    pub time: Option<String>,
    /// `#SBATCH --cpus-per-task` (and the threads of each task).
    pub cpus_per_task: Option<u32>,
}

/// The two scripts, written.
#[derive(Debug, Clone)]
pub struct Scripts {
    /// `slurm/array.sbatch`.
    pub array: PathBuf,
    /// `slurm/merge.sbatch`.
    pub merge: PathBuf,
}

/// Job ids of a submission.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Submitted {
    /// The job id of the array.
    pub array_job: String,
    /// The job id of the merge job.
    pub merge_job: String,
}

/// Single-quotes `text` for bash.
fn quote(text: &str) -> String {
    format!("'{}'", text.replace('\'', r"'\''"))
}

/// A value that goes onto an `#SBATCH` line, which cannot quote: no whitespace or quotes.
fn directive_value(what: &'static str, value: &str) -> Result<(), SlurmError> {
    if value.is_empty()
        || value
            .chars()
            .any(|c| c.is_whitespace() || c == '\'' || c == '"' || c.is_control())
    {
        return Err(SlurmError::Directive {
            what,
            value: value.to_string(),
        });
    }
    Ok(())
}

impl SlurmJob {
    /// Checks the values that go into `#SBATCH` lines.
    pub fn check(&self) -> Result<(), SlurmError> {
        if self.array == 0 {
            return Err(SlurmError::NoTasks);
        }
        directive_value("--out", &self.out.to_string_lossy())?;
        if let Some(p) = &self.partition {
            directive_value("--partition", p)?;
        }
        if let Some(t) = &self.time {
            directive_value("--time", t)?;
        }
        if self.cpus_per_task == Some(0) {
            return Err(SlurmError::NoCpus);
        }
        Ok(())
    }

    fn slurm_dir(&self) -> PathBuf {
        RunDir::new(&self.out).slurm()
    }

    fn common_directives(&self, job_name: &str, log: &str) -> String {
        let mut s = format!(
            "#SBATCH --job-name={job_name}\n#SBATCH --output={}\n",
            self.slurm_dir().join("logs").join(log).display()
        );
        if let Some(p) = &self.partition {
            s += &format!("#SBATCH --partition={p}\n");
        }
        if let Some(t) = &self.time {
            s += &format!("#SBATCH --time={t}\n");
        }
        s
    }

    /// The job array script.
    pub fn array_script(&self) -> String {
        let n = self.array;
        let mut s = String::from("#!/bin/bash\n");
        s += &self.common_directives(&format!("fogcal-{}", self.name), "%x-%A_%a.out");
        s += &format!("#SBATCH --array=0-{}\n", n - 1);
        if let Some(c) = self.cpus_per_task {
            s += &format!("#SBATCH --cpus-per-task={c}\n");
        }
        s += &format!(
            "# Written by `fogcal slurm`: sweep {:?} in {n} shards, one per array task.\n\
             # Task K runs shard K/{n} into shards/K-of-{n}/ of the output folder; a complete shard\n\
             # is skipped, an interrupted one resumes. Rerun failed tasks alone with\n\
             #   sbatch --array=K[,L...] {}\n\
             # then merge with `sbatch {}` (or `fogcal merge {}`).\n\
             set -euo pipefail\n\
             exec {} run {} --shard slurm/{n} --out {} --resume --yes --quiet --threads \"${{SLURM_CPUS_PER_TASK:-1}}\"\n",
            self.name,
            self.slurm_dir().join("array.sbatch").display(),
            self.slurm_dir().join("merge.sbatch").display(),
            self.out.display(),
            quote(&self.exe.to_string_lossy()),
            quote(&self.sweep.to_string_lossy()),
            quote(&self.out.to_string_lossy()),
        );
        s
    }

    /// The merge job script.
    pub fn merge_script(&self) -> String {
        let mut s = String::from("#!/bin/bash\n");
        s += &self.common_directives(&format!("fogcal-{}-merge", self.name), "%x-%j.out");
        s += &format!(
            "# Written by `fogcal slurm`: merges the {} shards of sweep {:?} (submit it with\n\
             # --dependency=afterok:<array job id>).\n\
             set -euo pipefail\n\
             exec {} merge {}\n",
            self.array,
            self.name,
            quote(&self.exe.to_string_lossy()),
            quote(&self.out.to_string_lossy()),
        );
        s
    }

    /// Writes both scripts (atomically) and creates the log folder.
    pub fn write(&self) -> Result<Scripts, SlurmError> {
        self.check()?;
        let logs = self.slurm_dir().join("logs");
        std::fs::create_dir_all(&logs).map_err(|source| SlurmError::Logs {
            path: logs.clone(),
            source,
        })?;
        let scripts = Scripts {
            array: self.slurm_dir().join("array.sbatch"),
            merge: self.slurm_dir().join("merge.sbatch"),
        };
        for (path, text) in [
            (&scripts.array, self.array_script()),
            (&scripts.merge, self.merge_script()),
        ] {
            tables::write_bytes_atomic(path, text.as_bytes())?;
        }
        Ok(scripts)
    }
}

/// The job id in `sbatch --parsable`'s output (`ID` or `ID;cluster`).
pub fn parse_job_id(stdout: &str) -> Option<String> {
    let id = stdout.trim().split(';').next()?.trim();
    (!id.is_empty() && id.bytes().all(|b| b.is_ascii_digit())).then(|| id.to_string())
}

fn sbatch(args: &[&str], script: &Path) -> Result<String, SlurmError> {
    let output = Command::new("sbatch")
        .arg("--parsable")
        .args(args)
        .arg(script)
        .output()
        .map_err(SlurmError::NoSbatch)?;
    let stdout = String::from_utf8_lossy(&output.stdout);
    if !output.status.success() {
        return Err(SlurmError::Sbatch {
            args: args.join(" "),
            script: script.to_path_buf(),
            status: output.status,
            stderr: String::from_utf8_lossy(&output.stderr).trim().to_string(),
        });
    }
    parse_job_id(&stdout).ok_or_else(|| SlurmError::NoJobId {
        script: script.to_path_buf(),
        stdout: stdout.trim().to_string(),
    })
}

/// Submits the array, then the merge job after it.
pub fn submit(scripts: &Scripts) -> Result<Submitted, SlurmError> {
    let array_job = sbatch(&[], &scripts.array)?;
    let dependency = format!("--dependency=afterok:{array_job}");
    let merge_job = sbatch(&[&dependency, "--kill-on-invalid-dep=yes"], &scripts.merge)?;
    Ok(Submitted {
        array_job,
        merge_job,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn job() -> SlurmJob {
        SlurmJob {
            name: "smoke".into(),
            exe: "/opt/fogcal bin/fogcal".into(),
            sweep: "/data/it's.toml".into(),
            out: "/scratch/out".into(),
            array: 7,
            partition: Some("short".into()),
            time: Some("00:10:00".into()),
            cpus_per_task: Some(4),
        }
    }

    #[test]
    fn array_script_holds_the_array_and_the_shard_command() {
        let s = job().array_script();
        assert!(s.starts_with("#!/bin/bash\n"));
        for line in [
            "#SBATCH --array=0-6\n",
            "#SBATCH --partition=short\n",
            "#SBATCH --time=00:10:00\n",
            "#SBATCH --cpus-per-task=4\n",
            "#SBATCH --output=/scratch/out/slurm/logs/%x-%A_%a.out\n",
            "exec '/opt/fogcal bin/fogcal' run '/data/it'\\''s.toml' --shard slurm/7 --out '/scratch/out' --resume --yes --quiet --threads \"${SLURM_CPUS_PER_TASK:-1}\"\n",
        ] {
            assert!(s.contains(line), "missing {line:?} in\n{s}");
        }
        let m = job().merge_script();
        assert!(
            m.contains("exec '/opt/fogcal bin/fogcal' merge '/scratch/out'\n"),
            "{m}"
        );
        assert!(!m.contains("--array"), "{m}");
    }

    #[test]
    fn unquotable_directive_values_are_refused() {
        let mut j = job();
        j.partition = Some("a b".into());
        assert!(j.check().unwrap_err().to_string().contains("--partition"));
        let mut j = job();
        j.out = "/tmp/with space".into();
        assert!(j.check().unwrap_err().to_string().contains("--out"));
        assert!(job().check().is_ok());
    }

    #[test]
    fn parsable_output_gives_the_job_id() {
        assert_eq!(parse_job_id("123\n"), Some("123".into()));
        assert_eq!(parse_job_id("77;cluster\n"), Some("77".into()));
        assert_eq!(parse_job_id("Submitted batch job 5"), None);
        assert_eq!(parse_job_id(""), None);
    }
}
