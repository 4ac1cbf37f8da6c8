//! The application: the only code that prints, exits, reads the environment or handles signals.
//!
//! [`cli`] parses the command line and dispatches to [`commands`] (one file per command);
//! [`progress`] draws progress on stderr, [`memory`] samples the process's memory for the
//! manifest, [`env`] reads the host name and Slurm's variables, [`slurm`] writes and submits
//! sbatch scripts; [`error`] is the error of the binary, into which every layer's error
//! converts.

pub mod cli;
pub mod commands;
pub mod env;
pub mod error;
pub mod memory;
pub mod progress;
pub mod slurm;
