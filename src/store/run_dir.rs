//! The output folder of a run: every file and folder name in it, in one place.
//!
//! ```text
//! OUT/                                  RunDir::new(OUT)
//!   fogcal.lock                         lock()            host and pid of the run writing here (crate::store::lock)
//!   sweep.json                          sweep_stamp()     {config_hash, config_toml}: written first
//!   checkpoints/                        checkpoints()
//!     b-NNNNNN.batch                    batch_file(n)     one file per batch of finished units
//!                                                         (NNNNNN = the batch's number)
//!     b-NNNNNN.runs.parquet             batch(n)          a batch as fogcal wrote them before
//!     b-NNNNNN.estimates.parquet                          the batch files: one Parquet pair
//!     u-SSSS-EEEEEE.runs.parquet        checkpoint(s, e)  one pair per unit: runs of fogcal before
//!     u-SSSS-EEEEEE.estimates.parquet                     the batches (SSSS = grid point, EEEEEE = seed)
//!   runs.parquet                        runs()            when the sweep is complete
//!   estimates.parquet                   estimates()
//!   summary.parquet                     summary()
//!   manifest.json                       manifest()        written last (crate::store::manifest)
//!   shards/                             shards()          `fogcal run --shard`, `fogcal merge`
//!     I-of-N/                           shard(s)          a run folder of one shard's units, and
//!       shard.json                      shard_manifest()  written when the shard is complete
//!     .merge-<pid>/                     merge_staging(p)  where `fogcal merge` builds the tables
//!   slurm/                              slurm()           `fogcal slurm`'s sbatch scripts and logs
//!   figures/                            figures()         `fogcal plot`'s default folder
//!   report.html, report.md              report_html(), report_markdown(): `fogcal report`'s defaults
//! ```
//!
//! [`RUN_OUTPUTS`] belong to `fogcal run`, [`DOCUMENTS`] are derived from its tables by `plot`
//! and `report`: `fogcal run --force` removes exactly those two lists ([`RunDir::run_outputs`]),
//! so that no figure or report of an earlier run remains beside the new tables. The shards and
//! the Slurm scripts stay: they are the inputs of `fogcal merge`, and array tasks may still be
//! writing into them (each shard folder has its own lock).

use std::path::{Path, PathBuf};

use crate::store::shard::Shard;

/// `sweep.json`: the configuration hash and text of the run in the folder.
pub const SWEEP_STAMP: &str = "sweep.json";
/// `checkpoints/`: one file per batch of finished units.
pub const CHECKPOINTS: &str = "checkpoints";
/// The end of a batch file's name: `b-NNNNNN.batch`.
const BATCH_FILE_SUFFIX: &str = ".batch";
/// The `runs` table of a finished run.
pub const RUNS: &str = "runs.parquet";
/// The `estimates` table of a finished run.
pub const ESTIMATES: &str = "estimates.parquet";
/// The `summary` table of a finished run.
pub const SUMMARY: &str = "summary.parquet";
/// The manifest of a finished run.
pub const MANIFEST: &str = "manifest.json";
/// The lock of the run writing into the folder.
pub const LOCK: &str = "fogcal.lock";
/// The folder of the shards of a sweep.
pub const SHARDS: &str = "shards";
/// The file that marks a shard complete.
pub const SHARD_MANIFEST: &str = "shard.json";
/// The folder of `fogcal slurm`'s scripts.
pub const SLURM: &str = "slurm";
/// `fogcal plot`'s default folder.
pub const FIGURES: &str = "figures";
/// `fogcal report`'s default HTML document.
pub const REPORT_HTML: &str = "report.html";
/// `fogcal report --format markdown`'s default document.
pub const REPORT_MARKDOWN: &str = "report.md";

/// The tables of a finished run, in the order the manifest lists them.
pub const TABLES: [&str; 3] = [RUNS, ESTIMATES, SUMMARY];

/// What `fogcal run` writes into its folder.
pub const RUN_OUTPUTS: [&str; 6] = [SWEEP_STAMP, RUNS, ESTIMATES, SUMMARY, MANIFEST, CHECKPOINTS];

/// What `fogcal plot` and `fogcal report` write into a run folder by default, from its tables.
pub const DOCUMENTS: [&str; 3] = [FIGURES, REPORT_HTML, REPORT_MARKDOWN];

/// The prefix of `fogcal merge`'s staging folders in `shards/` (followed by the merge's pid).
const MERGE_STAGING_PREFIX: &str = ".merge-";

/// The two partial tables of one checkpoint (a batch of units, or one unit) in `checkpoints/`.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct CheckpointFiles {
    /// Its rows of the `runs` table.
    pub runs: PathBuf,
    /// Its rows of the `estimates` table (written second: the checkpoint is complete when both
    /// exist).
    pub estimates: PathBuf,
}

impl CheckpointFiles {
    /// Both files exist (each file is written atomically).
    pub fn exist(&self) -> bool {
        self.runs.exists() && self.estimates.exists()
    }
}

/// What a checkpoint in `checkpoints/` is, from its files' names.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub enum CheckpointName {
    /// `b-NNNNNN`: a batch of units, numbered in the order written.
    Batch(u32),
    /// `u-SSSS-EEEEEE`: the one unit (grid point, seed), as fogcal wrote them before the batches.
    Unit {
        /// The grid point.
        sigma_index: u32,
        /// The seed.
        seed: u32,
    },
}

impl CheckpointName {
    /// The files' common stem.
    pub fn stem(self) -> String {
        match self {
            Self::Batch(n) => format!("b-{n:06}"),
            Self::Unit { sigma_index, seed } => format!("u-{sigma_index:04}-{seed:06}"),
        }
    }
}

/// What a file of a checkpoint is.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord)]
pub enum CheckpointKind {
    /// `b-NNNNNN.batch`: a whole batch, both tables ([`crate::store::batch_file`]).
    BatchFile,
    /// `STEM.runs.parquet`: the `runs` half of a Parquet pair (fogcal before the batch files).
    Runs,
    /// `STEM.estimates.parquet`: the `estimates` half of a Parquet pair.
    Estimates,
}

/// The checkpoint and kind of file that `name`, a file name in `checkpoints/`, is; `None` for
/// any other file (temporary files, merge scratch files, the empty tables of earlier versions).
pub fn checkpoint_file(name: &str) -> Option<(CheckpointName, CheckpointKind)> {
    let (stem, kind) = if let Some(stem) = name.strip_suffix(BATCH_FILE_SUFFIX) {
        (stem, CheckpointKind::BatchFile)
    } else if let Some(stem) = name.strip_suffix(".runs.parquet") {
        (stem, CheckpointKind::Runs)
    } else {
        (
            name.strip_suffix(".estimates.parquet")?,
            CheckpointKind::Estimates,
        )
    };
    let number = |digits: &str, width: usize| {
        (digits.len() >= width && digits.bytes().all(|b| b.is_ascii_digit()))
            .then(|| digits.parse::<u32>().ok())
            .flatten()
    };
    let parsed = if let Some(n) = stem.strip_prefix("b-") {
        CheckpointName::Batch(number(n, 6)?)
    } else {
        if kind == CheckpointKind::BatchFile {
            return None;
        }
        let (s, e) = stem.strip_prefix("u-")?.split_once('-')?;
        CheckpointName::Unit {
            sigma_index: number(s, 4)?,
            seed: number(e, 6)?,
        }
    };
    // Only the spelling the writer uses: a file renamed by hand is not a checkpoint.
    (parsed.stem() == stem).then_some((parsed, kind))
}

/// An output folder of `fogcal run` (or of one shard, or of `fogcal merge`): the paths of
/// everything in it.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct RunDir {
    root: PathBuf,
}

impl RunDir {
    /// The run folder at `root` (nothing is created).
    pub fn new(root: impl Into<PathBuf>) -> Self {
        Self { root: root.into() }
    }

    /// The folder itself.
    pub fn root(&self) -> &Path {
        &self.root
    }

    /// `sweep.json`.
    pub fn sweep_stamp(&self) -> PathBuf {
        self.root.join(SWEEP_STAMP)
    }

    /// `checkpoints/`.
    pub fn checkpoints(&self) -> PathBuf {
        self.root.join(CHECKPOINTS)
    }

    /// The checkpoint files of the unit (grid point `sigma_index`, `seed`), as fogcal wrote
    /// them before the batches.
    pub fn checkpoint(&self, sigma_index: u32, seed: u32) -> CheckpointFiles {
        self.checkpoint_files(CheckpointName::Unit { sigma_index, seed })
    }

    /// The file of batch number `index`.
    pub fn batch_file(&self, index: u32) -> PathBuf {
        self.checkpoints().join(format!(
            "{}{BATCH_FILE_SUFFIX}",
            CheckpointName::Batch(index).stem()
        ))
    }

    /// The Parquet pair of batch number `index`, as fogcal wrote batches before the batch
    /// files.
    pub fn batch(&self, index: u32) -> CheckpointFiles {
        self.checkpoint_files(CheckpointName::Batch(index))
    }

    /// The files of the checkpoint `name`.
    pub fn checkpoint_files(&self, name: CheckpointName) -> CheckpointFiles {
        self.checkpoint_named(&name.stem())
    }

    fn checkpoint_named(&self, stem: &str) -> CheckpointFiles {
        let dir = self.checkpoints();
        CheckpointFiles {
            runs: dir.join(format!("{stem}.runs.parquet")),
            estimates: dir.join(format!("{stem}.estimates.parquet")),
        }
    }

    /// `runs.parquet`.
    pub fn runs(&self) -> PathBuf {
        self.root.join(RUNS)
    }

    /// `estimates.parquet`.
    pub fn estimates(&self) -> PathBuf {
        self.root.join(ESTIMATES)
    }

    /// `summary.parquet`.
    pub fn summary(&self) -> PathBuf {
        self.root.join(SUMMARY)
    }

    /// `manifest.json`.
    pub fn manifest(&self) -> PathBuf {
        self.root.join(MANIFEST)
    }

    /// `fogcal.lock`.
    pub fn lock(&self) -> PathBuf {
        self.root.join(LOCK)
    }

    /// `shards/`.
    pub fn shards(&self) -> PathBuf {
        self.root.join(SHARDS)
    }

    /// `shards/I-of-N/`: the run folder of one shard.
    pub fn shard(&self, shard: Shard) -> RunDir {
        RunDir::new(self.shards().join(shard.folder_name()))
    }

    /// `shard.json` (in the folder of a shard).
    pub fn shard_manifest(&self) -> PathBuf {
        self.root.join(SHARD_MANIFEST)
    }

    /// `shards/.merge-<pid>/`: the staging folder of the merge run by process `pid`.
    pub fn merge_staging(&self, pid: u32) -> PathBuf {
        self.shards().join(format!("{MERGE_STAGING_PREFIX}{pid}"))
    }

    /// The pid of the merge whose staging folder is named `name`, if it is one.
    pub fn merge_staging_pid(name: &str) -> Option<u32> {
        name.strip_prefix(MERGE_STAGING_PREFIX)?.parse().ok()
    }

    /// `slurm/`.
    pub fn slurm(&self) -> PathBuf {
        self.root.join(SLURM)
    }

    /// `figures/`.
    pub fn figures(&self) -> PathBuf {
        self.root.join(FIGURES)
    }

    /// `report.html`.
    pub fn report_html(&self) -> PathBuf {
        self.root.join(REPORT_HTML)
    }

    /// `report.md`.
    pub fn report_markdown(&self) -> PathBuf {
        self.root.join(REPORT_MARKDOWN)
    }

    /// The paths of [`RUN_OUTPUTS`] and [`DOCUMENTS`]: what `fogcal run --force` removes.
    pub fn run_outputs(&self) -> impl Iterator<Item = PathBuf> + '_ {
        RUN_OUTPUTS
            .iter()
            .chain(DOCUMENTS.iter())
            .map(|name| self.root.join(name))
    }
}

/// The file of stage `index` when `inputs` partial files of `table` are merged in stages, in the
/// scratch folder `scratch` (removed once the stage above is merged).
pub fn merge_stage_file(scratch: &Path, table: &str, inputs: usize, index: usize) -> PathBuf {
    scratch.join(format!("merge-{table}-{inputs}-{index:05}.parquet"))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn paths_are_the_documented_names() {
        let d = RunDir::new("/r");
        let p = |s: &str| PathBuf::from(s);
        assert_eq!(d.sweep_stamp(), p("/r/sweep.json"));
        assert_eq!(d.checkpoints(), p("/r/checkpoints"));
        assert_eq!(
            d.checkpoint(3, 12),
            CheckpointFiles {
                runs: p("/r/checkpoints/u-0003-000012.runs.parquet"),
                estimates: p("/r/checkpoints/u-0003-000012.estimates.parquet"),
            }
        );
        assert_eq!(d.batch_file(7), p("/r/checkpoints/b-000007.batch"));
        assert_eq!(d.batch(7).runs, p("/r/checkpoints/b-000007.runs.parquet"));
        assert_eq!(d.runs(), p("/r/runs.parquet"));
        assert_eq!(d.estimates(), p("/r/estimates.parquet"));
        assert_eq!(d.summary(), p("/r/summary.parquet"));
        assert_eq!(d.manifest(), p("/r/manifest.json"));
        assert_eq!(d.lock(), p("/r/fogcal.lock"));
        let shard = d.shard(Shard::new(2, 7).unwrap());
        assert_eq!(shard.root(), Path::new("/r/shards/2-of-7"));
        assert_eq!(shard.shard_manifest(), p("/r/shards/2-of-7/shard.json"));
        assert_eq!(shard.manifest(), p("/r/shards/2-of-7/manifest.json"));
        assert_eq!(d.merge_staging(41), p("/r/shards/.merge-41"));
        assert_eq!(d.slurm(), p("/r/slurm"));
        assert_eq!(d.figures(), p("/r/figures"));
        assert_eq!(d.report_html(), p("/r/report.html"));
        assert_eq!(d.report_markdown(), p("/r/report.md"));
        assert_eq!(
            merge_stage_file(Path::new("/s"), "runs", 40, 2),
            p("/s/merge-runs-40-00002.parquet")
        );
    }

    #[test]
    fn names_parse_back() {
        let d = RunDir::new("/r");
        let staging = d.merge_staging(41);
        let name = staging.file_name().unwrap().to_str().unwrap();
        assert_eq!(RunDir::merge_staging_pid(name), Some(41));
        assert_eq!(RunDir::merge_staging_pid(".merge-x"), None);
        assert_eq!(RunDir::merge_staging_pid("1-of-3"), None);
        let name = |p: &Path| p.file_name().unwrap().to_str().unwrap().to_string();
        for (files, stem) in [
            (
                d.checkpoint(0, 5),
                CheckpointName::Unit {
                    sigma_index: 0,
                    seed: 5,
                },
            ),
            (d.batch(17), CheckpointName::Batch(17)),
            (d.batch(1_234_567), CheckpointName::Batch(1_234_567)),
        ] {
            assert_eq!(
                checkpoint_file(&name(&files.runs)),
                Some((stem, CheckpointKind::Runs))
            );
            assert_eq!(
                checkpoint_file(&name(&files.estimates)),
                Some((stem, CheckpointKind::Estimates))
            );
        }
        for n in [0, 17, 1_234_567] {
            assert_eq!(
                checkpoint_file(&name(&d.batch_file(n))),
                Some((CheckpointName::Batch(n), CheckpointKind::BatchFile))
            );
        }
        for other in [
            // The row-less tables fogcal wrote there before the batch files, for a run whose
            // units all failed.
            String::from("empty.estimates.parquet"),
            ".b-000001.runs.parquet.tmp-12-0".into(),
            "b-1.runs.parquet".into(),
            "b-00000x.runs.parquet".into(),
            "u-0001-000002.summary.parquet".into(),
            "merge-runs-40-00002.parquet".into(),
            "u-0001-000002.batch".into(),
            "b-1.batch".into(),
            ".b-000001.batch.tmp-12-0".into(),
        ] {
            assert_eq!(checkpoint_file(&other), None, "{other}");
        }
    }

    #[test]
    fn force_removes_the_run_outputs_and_the_documents_only() {
        let d = RunDir::new("/r");
        let outputs: Vec<PathBuf> = d.run_outputs().collect();
        for p in [
            d.sweep_stamp(),
            d.checkpoints(),
            d.runs(),
            d.estimates(),
            d.summary(),
            d.manifest(),
            d.figures(),
            d.report_html(),
            d.report_markdown(),
        ] {
            assert!(outputs.contains(&p), "{} is not removed", p.display());
        }
        // Never the lock (held by the run that removes), the shards or the Slurm scripts.
        for p in [d.lock(), d.shards(), d.slurm()] {
            assert!(!outputs.contains(&p), "{} is removed", p.display());
        }
        assert_eq!(outputs.len(), RUN_OUTPUTS.len() + DOCUMENTS.len());
    }
}
