//! `fogcal run --shard`: which shard this process runs (`I/N`, or from Slurm's job array
//! variables), and running it into `OUT/shards/I-of-N/` (the files: [`crate::store::shard`]).

use std::path::PathBuf;
use std::sync::atomic::AtomicBool;

use crate::app::commands::run::sweep::{RunOptions, RunReport, SweepError, run_units};
use crate::app::env;
use crate::app::error::Error;
use crate::config::Config;
use crate::engine::plan;
use crate::store::identity::ConfigIdentity;
use crate::store::run_dir::RunDir;
use crate::store::shard::{self, Shard, ShardError, ShardManifest};

/// The `--shard` argument: `I/N`, `slurm` or `slurm/N`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ShardSpec {
    /// `I/N`: this shard.
    Fixed(Shard),
    /// `slurm`: the whole job array is the sharding. I = SLURM_ARRAY_TASK_ID -
    /// SLURM_ARRAY_TASK_MIN (0 when unset), N = SLURM_ARRAY_TASK_COUNT; the array must be a
    /// contiguous range (`--array=A-B`, no step, no list).
    Slurm,
    /// `slurm/N`: I = SLURM_ARRAY_TASK_ID, N given; the array indices are the shard indices, so
    /// any subset of `--array=0-(N-1)` may run (the reruns of failed tasks). `fogcal slurm`'s
    /// scripts use this form.
    SlurmOf(usize),
}

/// A `--shard` that does not parse, or that the Slurm environment does not resolve.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum ShardSpecError {
    /// I or N is not a number.
    #[error("{text:?}: {what} = {value:?} is not a whole number")]
    NotANumber {
        /// The argument.
        text: String,
        /// `I` or `N`.
        what: &'static str,
        /// The text in its place.
        value: String,
    },
    /// Not of the forms `I/N`, `slurm`, `slurm/N`.
    #[error("{text:?}: expected I/N (shard I of N, I from 0 to N-1), slurm or slurm/N")]
    Form {
        /// The argument.
        text: String,
    },
    /// I and N name no shard.
    #[error("{text:?}: {source}")]
    NoSuchShard {
        /// The argument.
        text: String,
        /// Why.
        source: ShardError,
    },
    /// A Slurm variable that is not a number.
    #[error("--shard slurm: {name} = {value:?} is not a whole number")]
    Variable {
        /// The variable.
        name: &'static str,
        /// Its value.
        value: String,
    },
    /// Not a task of a job array.
    #[error(
        "--shard slurm: SLURM_ARRAY_TASK_ID is not set, so this is not a task of a Slurm job array: submit with sbatch --array=0-(N-1) (see `fogcal slurm`), or give the shard yourself with --shard I/N"
    )]
    NoTaskId,
    /// `--shard slurm` without the array's size.
    #[error(
        "--shard slurm: SLURM_ARRAY_TASK_ID is set but SLURM_ARRAY_TASK_COUNT is not: run inside a job array task, or give the number of shards with --shard slurm/N"
    )]
    NoTaskCount,
    /// `--shard slurm` in an array with a step or a list.
    #[error(
        "--shard slurm: the job array is not one contiguous range (SLURM_ARRAY_TASK_MIN = {min}, SLURM_ARRAY_TASK_MAX = {max}, SLURM_ARRAY_TASK_COUNT = {count}); submit it with --array=0-(N-1), or use --shard slurm/N, which takes the task id as the shard index"
    )]
    NotContiguous {
        /// SLURM_ARRAY_TASK_MIN.
        min: usize,
        /// SLURM_ARRAY_TASK_MAX.
        max: usize,
        /// SLURM_ARRAY_TASK_COUNT.
        count: usize,
    },
    /// The task id is outside the array.
    #[error(
        "--shard slurm: SLURM_ARRAY_TASK_ID = {id} is outside the array (SLURM_ARRAY_TASK_MIN = {min}, SLURM_ARRAY_TASK_COUNT = {count})"
    )]
    OutsideArray {
        /// SLURM_ARRAY_TASK_ID.
        id: usize,
        /// SLURM_ARRAY_TASK_MIN.
        min: usize,
        /// SLURM_ARRAY_TASK_COUNT.
        count: usize,
    },
    /// The array's task gives no shard.
    #[error("--shard slurm: {0}")]
    ArrayShard(ShardError),
    /// `--shard slurm/N` in an array of more than N tasks.
    #[error("--shard slurm/{n}: the job array has {count} tasks (SLURM_ARRAY_TASK_COUNT), more than the {n} shards: submit with --array=0-{}", n - 1)]
    TooManyTasks {
        /// N.
        n: usize,
        /// SLURM_ARRAY_TASK_COUNT.
        count: usize,
    },
    /// `--shard slurm/N` in a task whose id is no shard index.
    #[error("--shard slurm/{n}: SLURM_ARRAY_TASK_ID = {id} is not a shard index (0..={}): submit with --array=0-{} or a subset of it", n - 1, n - 1)]
    NotAShardIndex {
        /// N.
        n: usize,
        /// SLURM_ARRAY_TASK_ID.
        id: usize,
    },
}

impl std::str::FromStr for ShardSpec {
    type Err = ShardSpecError;

    fn from_str(text: &str) -> Result<Self, ShardSpecError> {
        let whole = |what: &'static str, n: &str| {
            n.trim()
                .parse::<usize>()
                .map_err(|_| ShardSpecError::NotANumber {
                    text: text.to_string(),
                    what,
                    value: n.to_string(),
                })
        };
        let shard = |index, count| {
            Shard::new(index, count).map_err(|source| ShardSpecError::NoSuchShard {
                text: text.to_string(),
                source,
            })
        };
        if text == "slurm" {
            return Ok(Self::Slurm);
        }
        if let Some(n) = text.strip_prefix("slurm/") {
            let n = whole("N", n)?;
            shard(0, n)?;
            return Ok(Self::SlurmOf(n));
        }
        let Some((i, n)) = text.split_once('/') else {
            return Err(ShardSpecError::Form {
                text: text.to_string(),
            });
        };
        let i = whole("I", i)?;
        shard(i, whole("N", n)?).map(Self::Fixed)
    }
}

impl ShardSpec {
    /// The shard to run; `env` reads an environment variable (the Slurm ones for `slurm`).
    pub fn resolve(&self, env: impl Fn(&str) -> Option<String>) -> Result<Shard, ShardSpecError> {
        let number = |name: &'static str| -> Result<Option<usize>, ShardSpecError> {
            env(name)
                .map(|v| {
                    v.trim()
                        .parse::<usize>()
                        .map_err(|_| ShardSpecError::Variable { name, value: v })
                })
                .transpose()
        };
        let task_id = || number("SLURM_ARRAY_TASK_ID")?.ok_or(ShardSpecError::NoTaskId);
        match *self {
            Self::Fixed(s) => Ok(s),
            Self::Slurm => {
                let id = task_id()?;
                let count = number("SLURM_ARRAY_TASK_COUNT")?.ok_or(ShardSpecError::NoTaskCount)?;
                let min = number("SLURM_ARRAY_TASK_MIN")?.unwrap_or(0);
                if let Some(max) = number("SLURM_ARRAY_TASK_MAX")?
                    && (max < min || max - min + 1 != count)
                {
                    return Err(ShardSpecError::NotContiguous { min, max, count });
                }
                if id < min || id - min >= count {
                    return Err(ShardSpecError::OutsideArray { id, min, count });
                }
                Shard::new(id - min, count).map_err(ShardSpecError::ArrayShard)
            }
            Self::SlurmOf(n) => {
                let id = task_id()?;
                if let Some(count) = number("SLURM_ARRAY_TASK_COUNT")?
                    && count > n
                {
                    return Err(ShardSpecError::TooManyTasks { n, count });
                }
                Shard::new(id, n).map_err(|_| ShardSpecError::NotAShardIndex { n, id })
            }
        }
    }
}

/// What [`run_shard`] did.
#[derive(Debug)]
pub enum ShardOutcome {
    /// The shard was complete already: nothing ran.
    Skipped {
        /// Its folder.
        dir: PathBuf,
    },
    /// The shard ran (completely, or interrupted, or only `--only` units: see the report).
    Ran(Box<RunReport>),
}

/// Runs shard `shard` of the sweep `cfg` into `opts.out/shards/I-of-N/` (see
/// [`crate::store::shard`]); a complete shard is skipped unless `--force`.
pub fn run_shard(
    cfg: &Config,
    opts: &RunOptions,
    shard: Shard,
    cancel: &AtomicBool,
) -> Result<ShardOutcome, Error> {
    let all = plan::units(cfg);
    if shard.count > all.len() {
        return Err(SweepError::TooManyShards {
            shard,
            sweep: cfg.name.clone(),
            units: all.len(),
        }
        .into());
    }
    let dir = RunDir::new(&opts.out).shard(shard);
    if !opts.force && shard::is_complete(&dir, shard, &ConfigIdentity::of(cfg)) {
        return Ok(ShardOutcome::Skipped {
            dir: dir.root().to_path_buf(),
        });
    }
    // Out of date (failed units to retry, or --force): not complete until rewritten.
    shard::mark_incomplete(&dir)?;
    let shard_opts = RunOptions {
        out: dir.root().to_path_buf(),
        ..opts.clone()
    };
    let report = run_units(cfg, &shard_opts, shard.units(&all), cancel)?;
    if let Some(manifest) = &report.manifest {
        ShardManifest::new(
            cfg,
            shard,
            &all,
            &dir,
            manifest.clone(),
            env::shard_origin(),
        )?
        .write(&dir)?;
    }
    Ok(ShardOutcome::Ran(Box::new(report)))
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::collections::HashMap;

    #[test]
    fn spec_parses_and_rejects() {
        assert_eq!(
            "2/7".parse::<ShardSpec>(),
            Ok(ShardSpec::Fixed(Shard { index: 2, count: 7 }))
        );
        assert_eq!("slurm".parse::<ShardSpec>(), Ok(ShardSpec::Slurm));
        assert_eq!("slurm/4".parse::<ShardSpec>(), Ok(ShardSpec::SlurmOf(4)));
        for bad in [
            "7/7", "1/0", "a/3", "3", "-1/3", "slurm/0", "slurm/x", "1/2/3",
        ] {
            assert!(bad.parse::<ShardSpec>().is_err(), "{bad}");
        }
        assert_eq!(
            "13/13".parse::<ShardSpec>().unwrap_err().to_string(),
            "\"13/13\": shard index 13 is out of range for 13 shards (0..=12)"
        );
        assert_eq!(
            "a/3".parse::<ShardSpec>().unwrap_err().to_string(),
            "\"a/3\": I = \"a\" is not a whole number"
        );
    }

    fn env(pairs: &[(&str, &str)]) -> impl Fn(&str) -> Option<String> {
        let map: HashMap<String, String> = pairs
            .iter()
            .map(|(k, v)| (k.to_string(), v.to_string()))
            .collect();
        move |k| map.get(k).cloned()
    }

    #[test]
    fn slurm_spec_reads_the_array_task() {
        let full = [
            ("SLURM_ARRAY_TASK_ID", "3"),
            ("SLURM_ARRAY_TASK_COUNT", "4"),
            ("SLURM_ARRAY_TASK_MIN", "0"),
            ("SLURM_ARRAY_TASK_MAX", "3"),
        ];
        assert_eq!(
            ShardSpec::Slurm.resolve(env(&full)),
            Ok(Shard::new(3, 4).unwrap())
        );
        // An array from 1: the index is counted from SLURM_ARRAY_TASK_MIN.
        let from_one = [
            ("SLURM_ARRAY_TASK_ID", "1"),
            ("SLURM_ARRAY_TASK_COUNT", "4"),
            ("SLURM_ARRAY_TASK_MIN", "1"),
            ("SLURM_ARRAY_TASK_MAX", "4"),
        ];
        assert_eq!(
            ShardSpec::Slurm.resolve(env(&from_one)),
            Ok(Shard::new(0, 4).unwrap())
        );
        // A rerun of task 5 of 7 alone (sbatch --array=5): slurm/N keeps the index.
        let rerun = [
            ("SLURM_ARRAY_TASK_ID", "5"),
            ("SLURM_ARRAY_TASK_COUNT", "1"),
            ("SLURM_ARRAY_TASK_MIN", "5"),
            ("SLURM_ARRAY_TASK_MAX", "5"),
        ];
        assert_eq!(
            ShardSpec::SlurmOf(7).resolve(env(&rerun)),
            Ok(Shard::new(5, 7).unwrap())
        );
        let fixed = ShardSpec::Fixed(Shard::new(1, 2).unwrap());
        assert_eq!(fixed.resolve(env(&[])), Ok(Shard::new(1, 2).unwrap()));
    }

    #[test]
    fn slurm_spec_errors_name_the_variable() {
        type Case<'a> = (ShardSpec, &'a [(&'a str, &'a str)], &'a str);
        let cases: [Case; 7] = [
            (ShardSpec::Slurm, &[], "SLURM_ARRAY_TASK_ID is not set"),
            (
                ShardSpec::Slurm,
                &[("SLURM_ARRAY_TASK_ID", "1")],
                "SLURM_ARRAY_TASK_COUNT is not",
            ),
            (
                ShardSpec::Slurm,
                &[
                    ("SLURM_ARRAY_TASK_ID", "x"),
                    ("SLURM_ARRAY_TASK_COUNT", "2"),
                ],
                "SLURM_ARRAY_TASK_ID = \"x\" is not a whole number",
            ),
            (
                ShardSpec::Slurm,
                &[
                    ("SLURM_ARRAY_TASK_ID", "2"),
                    ("SLURM_ARRAY_TASK_COUNT", "2"),
                ],
                "outside the array",
            ),
            (
                ShardSpec::Slurm,
                &[
                    ("SLURM_ARRAY_TASK_ID", "2"),
                    ("SLURM_ARRAY_TASK_COUNT", "3"),
                    ("SLURM_ARRAY_TASK_MIN", "0"),
                    ("SLURM_ARRAY_TASK_MAX", "4"),
                ],
                "not one contiguous range",
            ),
            (
                ShardSpec::SlurmOf(3),
                &[("SLURM_ARRAY_TASK_ID", "3")],
                "SLURM_ARRAY_TASK_ID = 3 is not a shard index (0..=2)",
            ),
            (
                ShardSpec::SlurmOf(3),
                &[
                    ("SLURM_ARRAY_TASK_ID", "0"),
                    ("SLURM_ARRAY_TASK_COUNT", "5"),
                ],
                "more than the 3 shards",
            ),
        ];
        for (spec, vars, expected) in cases {
            let err = spec.resolve(env(vars)).unwrap_err().to_string();
            assert!(err.contains(expected), "{vars:?}: {err}");
        }
    }
}
