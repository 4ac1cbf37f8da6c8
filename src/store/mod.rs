//! The store: the only file I/O. It owns the output folder of a run and everything in it.
//!
//! - [`run_dir`]: every path of an output folder ([`run_dir::RunDir`]);
//! - [`lock`]: one writer per folder, also across the hosts of a cluster;
//! - [`identity`] and [`prepare`]: the configuration's hash, `sweep.json`, and opening a folder
//!   for a run (`--resume`, `--force`); [`grid`]: the grid points and their costs that
//!   `sweep.json` and the manifest list;
//! - [`records`], [`checkpoint`] and [`batch_file`]: a finished unit as table rows, its
//!   checkpoint batches, and the format of their files;
//! - [`assemble`]: the final tables from checkpoints or shard tables;
//! - [`manifest`]: `manifest.json`, written last and read back as a type;
//! - [`shard`] and [`merge`]: the files of the shards of a sweep, and their merge;
//! - [`tables`]: the Parquet format of every table;
//! - [`run_state`]: what a folder holds (no run, an unfinished, finished or merged run) and the
//!   command that finishes or rebuilds it, for the messages that point to the fix;
//! - [`shell`]: paths and values quoted as shell words, for every command a message prints;
//! - [`error`]: what can go wrong, with what to do about it.
//!
//! The store prints nothing and reads no environment: callers pass resolved values (the host
//! name, the Slurm job ids) and report what the store returns.

pub mod assemble;
pub mod batch_file;
pub mod checkpoint;
pub mod command_folder;
pub mod error;
pub mod grid;
pub mod gyro_record;
pub mod identity;
pub mod lock;
pub mod manifest;
pub mod merge;
pub mod prepare;
pub mod records;
pub mod run_dir;
pub mod run_state;
pub mod shard;
pub mod shell;
pub mod tables;

pub use error::StoreError;
